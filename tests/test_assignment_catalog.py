"""Assignment: catalog files, validation messages, candidates and fibers."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from astrobot_mnf import kinematics as kin
from astrobot_mnf.assignment import (
    Catalog,
    CatalogError,
    find_candidates,
    load_catalog,
    parse_catalog_csv,
    parse_catalog_json,
    random_catalog,
    save_catalog,
)
from astrobot_mnf.assignment.fibers import layout_fibers
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import GEOMETRIES, HexSpec, Layout, generate_hex, preset_layout


@pytest.fixture(scope="module")
def demo():
    return CollisionModel(preset_layout("demo-19"))


# -- files ----------------------------------------------------------------------
def test_csv_round_trip_and_defaults(tmp_path):
    cat = parse_catalog_csv("# a comment\nid,x,y,weight\na,1.5,-2,3\nb,0,0,\n")
    assert list(cat.ids) == ["a", "b"]
    np.testing.assert_array_equal(cat.weight, [3.0, 1.0])
    np.testing.assert_array_equal(cat.xy, [[1.5, -2.0], [0.0, 0.0]])
    assert list(cat.fiber) == ["", ""]
    for name in ("c.csv", "c.json"):
        save_catalog(cat, tmp_path / name)
        back = load_catalog(tmp_path / name)
        np.testing.assert_array_equal(back.xy, cat.xy)
        np.testing.assert_array_equal(back.weight, cat.weight)
        assert list(back.ids) == list(cat.ids)


def test_json_bare_list_and_integer_ids():
    cat = parse_catalog_json('[{"id": 7, "x": 1, "y": 2, "fiber": "boss"}]')
    assert cat.ids[0] == "7" and cat.fiber[0] == "boss" and cat.weight[0] == 1.0


@pytest.mark.parametrize(
    "text, words",
    [
        ("id,x\na,1\n", "missing column 'y'"),
        ("id,x,y,mag\na,1,2,3\n", "unknown column 'mag'"),
        ("id,x,y\na,1,2\nb,one,2\n", "line 3, x: not a number: 'one'"),
        ("id,x,y\na,1,nan\n", "line 2, y: must be a finite number"),
        ("id,x,y,weight\na,1,2,0\n", "line 2, weight: must be finite, > 0"),
        ("id,x,y,weight\na,1,2,-1\n", "weight"),
        ("id,x,y\na,1,2\nb,3,4\na,5,6\n", "line 4, id: duplicate target id 'a' (first at line 2)"),
        ("id,x,y\na,1,2,9\n", "line 2: 4 cells, header has 3 columns"),
        ("id,x,y\n,1,2\n", "line 2, id: empty target id"),
        ("# only a comment\n", "empty CSV"),
    ],
)
def test_bad_csv_names_the_row_and_field(text, words):
    with pytest.raises(CatalogError) as exc:
        parse_catalog_csv(text, "cat.csv")
    assert words in str(exc.value) and str(exc.value).startswith("cat.csv: ")
    assert isinstance(exc.value, InputError)


@pytest.mark.parametrize(
    "doc, words",
    [
        ({"format": "nope", "version": 1, "targets": []}, "$.format"),
        ({"format": "astrobot-mnf-catalog", "version": 2, "targets": []}, "$.version"),
        ([{"id": "a", "x": 1}], "$.targets[0]: missing 'y'"),
        ([{"id": "a", "x": 1, "y": 2, "mag": 3}], "$.targets[0].mag: unknown key"),
        ([{"id": "a", "x": "1", "y": 2}], "$.targets[0].x: expected a finite number"),
        ([{"id": True, "x": 1, "y": 2}], "$.targets[0].id"),
        ([{"id": "a", "x": 1, "y": 2, "fiber": 3}], "$.targets[0].fiber"),
        ([{"id": "a", "x": 1, "y": 2, "weight": 0}], "$.targets[0], weight"),
        ([{"id": "a", "x": 1, "y": 2}, {"id": "a", "x": 1, "y": 2}], "$.targets[1], id"),
    ],
)
def test_bad_json_names_the_entry(doc, words):
    with pytest.raises(CatalogError) as exc:
        parse_catalog_json(json.dumps(doc), "cat.json")
    assert words in str(exc.value)


def test_json_rejects_nan_literals_and_missing_files(tmp_path):
    with pytest.raises(CatalogError, match="non-finite"):
        parse_catalog_json('[{"id": "a", "x": NaN, "y": 0}]')
    with pytest.raises(CatalogError, match="no such file"):
        load_catalog(tmp_path / "missing.csv")


def test_random_catalog_is_seeded_and_uniform_weights(demo):
    a, b = random_catalog(demo.layout, 300, 4), random_catalog(demo.layout, 300, 4)
    c = random_catalog(demo.layout, 300, 5)
    np.testing.assert_array_equal(a.xy, b.xy)
    assert not np.array_equal(a.xy, c.xy)
    assert set(np.unique(a.weight)) == {1.0, 2.0, 3.0}
    with pytest.raises(InputError):
        random_catalog(demo.layout, -1, 0)


# -- candidates ------------------------------------------------------------------
def _brute_pairs(model, catalog):
    """(robot, target) pairs reachable by brute force over every robot and target."""
    arr = model.arrays
    out = set()
    for t, xy in enumerate(catalog.xy):
        full = np.broadcast_to(xy, arr.base.shape).copy()
        _, ok = kin.inverse(arr, full)
        out |= {(int(i), t) for i in np.flatnonzero(ok & ~arr.offline)}
    return out


def test_candidates_match_brute_force_and_place_the_fiber(demo):
    cat = random_catalog(demo.layout, 400, 2)
    cands = find_candidates(demo, cat)
    got = {(int(r), int(t)) for r, t in zip(cands.robot, cands.target, strict=True)}
    assert got == _brute_pairs(demo, cat) and len(got) > 50
    full = demo.arrays.parked.copy()
    for k in range(len(cands)):  # fiber of each candidate on its target, within limits
        full[cands.robot[k]] = cands.angles[k]
    np.testing.assert_allclose(
        kin.fiber(demo.arrays, full)[cands.robot[-1]], cat.xy[cands.target[-1]], atol=1e-9
    )
    rows = np.arange(len(cands))
    tip = np.stack([demo.arrays.beta_len[cands.robot], np.zeros(len(cands))], 1)
    _, reach, fits = kin.inverse_branches(
        demo.arrays, cat.xy[cands.target], tip, robots=cands.robot
    )
    assert (reach & fits[rows, cands.branch]).all()


@settings(max_examples=30, deadline=None)
@given(
    alpha=st.floats(0.0, 2 * math.pi - 1e-6),
    beta=st.floats(0.05, math.pi - 0.05),
    u=st.floats(5.0, 20.0),
    v=st.floats(-3.0, 3.0),
)
def test_both_branches_invert_the_offset_fiber(alpha, beta, u, v):
    arr = preset_layout("demo-19").arrays
    n = len(arr.ids)
    ang = np.tile([alpha, beta], (n, 1))
    off = np.tile([u, v], (n, 1))
    xy = kin.fiber_xy(arr, ang, off)
    sol, reach, fits = kin.inverse_branches(arr, xy, off, robots=np.arange(n))
    ok = reach[:, None] & fits
    # the pose we started from is one of the branches unless its beta leaves the limits
    start_ok = kin.within_limits(arr, ang)
    assert (ok.any(axis=1) | ~start_ok).all()
    for k in range(2):
        rows = ok[:, k]
        back = kin.fiber_xy(arr, np.where(rows[:, None], sol[:, k], 0.0), off)
        np.testing.assert_allclose(back[rows], xy[rows], atol=1e-7)
        assert kin.within_limits(arr, np.where(rows[:, None], sol[:, k], 0.0))[rows].all()


def _with_fibers(layout: Layout, fibers) -> Layout:
    robots = tuple(dataclasses.replace(r, fibers=fibers) for r in layout.robots)
    return dataclasses.replace(layout, robots=robots)


def test_named_fibers_only_where_the_layout_knows_them(demo):
    cat = parse_catalog_csv("id,x,y,fiber\na,10,5,boss\nb,12,-3,\n")
    with pytest.raises(CatalogError, match="unknown fiber 'boss'"):
        find_candidates(demo, cat)
    lay = _with_fibers(demo.layout, (("boss", 15.0, 0.0), ("apogee", 14.0, 1.5)))
    model = CollisionModel(lay)
    fs = layout_fibers(lay)
    assert set(fs.names) == {"boss", "apogee"}
    cands = find_candidates(model, cat)
    names = [fs.names[f] for f in cands.fiber]
    assert all(n == "boss" for n, t in zip(names, cands.target, strict=True) if t == 0)
    assert {n for n, t in zip(names, cands.target, strict=True) if t == 1} == {"boss", "apogee"}
    full = model.arrays.parked.copy()
    k = int(np.flatnonzero(np.array(names) == "apogee")[0])
    full[cands.robot[k]] = cands.angles[k]
    pos = kin.fiber_xy(model.arrays, full, fs.offsets[cands.fiber[k]])[cands.robot[k]]
    np.testing.assert_allclose(pos, cat.xy[cands.target[k]], atol=1e-9)
    with pytest.raises(CatalogError, match="science fibers: apogee, boss"):
        find_candidates(model, parse_catalog_csv("id,x,y,fiber\na,10,5,metrology\n"))


def test_both_elbow_branches_when_the_limits_allow():
    geom = dataclasses.replace(GEOMETRIES["sdss-v"], beta_limits=(-180.0, 180.0))
    model = CollisionModel(generate_hex(HexSpec(geom, 22.4, rings=1)))
    cat = Catalog.from_arrays(["a"], [[10.0, 3.0]])
    cands = find_candidates(model, cat)
    centre = cands.robot == 0
    assert sorted(cands.branch[centre]) == [0, 1]
    assert not np.allclose(cands.angles[centre][0], cands.angles[centre][1])


def test_empty_catalog_has_no_candidates(demo):
    cands = find_candidates(demo, Catalog.from_arrays([], np.zeros((0, 2))))
    assert len(cands) == 0
