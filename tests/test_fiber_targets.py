"""Targets that name a fiber (``fiber`` column): read, write, resolve with the fiber's offset."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from astrobot_mnf import kinematics as kin
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.pairs import robots_in_collision
from astrobot_mnf.errors import TargetsError
from astrobot_mnf.layout import bundled_layout_path, load_layout
from astrobot_mnf.targets import (
    assign_targets,
    load_targets,
    parse_csv,
    parse_json,
    save_targets,
)


@pytest.fixture(scope="module")
def model():
    return CollisionModel(load_layout(bundled_layout_path("sdss-v-wok")))


def _poses(model, seed=0, k=40):
    """Random poses for ``k`` robots, the rest folded, without any collision."""
    arr = model.arrays
    rng = np.random.default_rng(seed)
    q = arr.parked.copy()
    idx = rng.choice(arr.ids.size, k, replace=False)
    q[idx] = np.column_stack([rng.uniform(0, 2 * np.pi, k), rng.uniform(0.3, 2.8, k)])
    bad = robots_in_collision(model, q)
    q[bad] = arr.parked[bad]
    return q, np.setdiff1d(idx, np.flatnonzero(bad))


def _csv(rows):
    return "robot,x,y,fiber\n" + "\n".join(f"{r},{x!r},{y!r},{f}" for r, x, y, f in rows)


@pytest.mark.parametrize("fiber", ["boss", "apogee", "metrology"])
def test_fiber_targets_resolve_to_the_instrument_angles(model, fiber):
    layout, arr = model.layout, model.arrays
    q, idx = _poses(model)
    off = layout.fiber_offsets(fiber)
    idx = idx[np.isfinite(off[idx, 0])]  # boss-only holes carry no apogee fiber
    assert idx.size >= 10
    xy = kin.fiber_xy(arr, q, off)
    rows = [(int(arr.ids[i]), float(xy[i, 0]), float(xy[i, 1]), fiber) for i in idx]
    got = assign_targets(model, parse_csv(_csv(rows)))
    assert got.n_targets == idx.size, got.report()
    assert np.allclose(got.angles[idx], q[idx], atol=1e-9)


def test_default_fiber_differs_from_an_offset_one(model):
    arr = model.arrays
    q, idx = _poses(model, seed=2)
    boss = kin.fiber_xy(arr, q, model.layout.fiber_offsets("boss"))
    rows = [(int(arr.ids[i]), float(boss[i, 0]), float(boss[i, 1]), "") for i in idx]
    plain = assign_targets(model, parse_csv(_csv(rows)))
    # without the fiber column the point is taken for the (metrology) fiber: other angles
    ok = plain.has_target[idx]
    assert ok.any() and not np.allclose(plain.angles[idx][ok], q[idx][ok], atol=1e-3)


def test_missing_fiber_and_unreachable_are_reported(model):
    layout, arr = model.layout, model.arrays
    boss_only = [i for i, r in enumerate(layout.robots) if r.fiber_offset("apogee") is None]
    i, j = boss_only[0], boss_only[40]
    far = arr.base[j] + [22.5, 0.0]  # beyond 7.4 + 14.97 mm, the boss fiber's reach
    rows = [
        (int(arr.ids[i]), float(arr.base[i, 0] + 15), float(arr.base[i, 1]), "apogee"),
        (int(arr.ids[j]), float(far[0]), float(far[1]), "boss"),
    ]
    rep = assign_targets(model, parse_csv(_csv(rows))).report()
    assert rep["by_reason"] == {"no_fiber": 1, "unreachable": 1}
    detail = next(p["detail"] for p in rep["problems"] if p["reason"] == "unreachable")
    assert "22.37" in detail  # the boss fiber's annulus, not the default fiber's 21.71


def test_the_boss_fiber_reaches_farther_than_the_default(model):
    arr = model.arrays
    j = 40
    # 22.2 mm from the base: past the metrology fiber (21.71 mm), within the boss (22.37 mm)
    pt = arr.base[j] + [0.0, -22.2]
    rows = [(int(arr.ids[j]), float(pt[0]), float(pt[1]), f) for f in ("boss",)]
    assert assign_targets(model, parse_csv(_csv(rows))).n_targets == 1
    rows = [(int(arr.ids[j]), float(pt[0]), float(pt[1]), "")]
    rep = assign_targets(model, parse_csv(_csv(rows))).report()
    assert rep["by_reason"] == {"unreachable": 1}


def test_fiber_is_ignored_for_angle_targets(model):
    rid = int(model.arrays.ids[10])
    t = parse_json(json.dumps([{"robot": rid, "alpha": 30.0, "beta": 90.0, "fiber": "apogee"}]))
    got = assign_targets(model, t)
    assert got.n_targets == 1
    assert np.allclose(got.angles[10], np.radians([30.0, 90.0]))


def test_read_write_round_trip(tmp_path):
    text = "robot,x,y,alpha,beta,fiber\n1,1.5,2.5,,,boss\n2,,,10,20,\n3,3,4,,,apogee\n"
    t = parse_csv(text)
    assert t.fibers == ("boss", "", "apogee")
    for name in ("t.csv", "t.json"):
        save_targets(t, tmp_path / name)
        again = load_targets(tmp_path / name)
        assert again.fibers == t.fibers
        assert np.allclose(again.xy, t.xy, equal_nan=True)
    plain = parse_csv("robot,x,y\n1,1,2\n")
    assert plain.fibers == ()
    save_targets(plain, tmp_path / "p.csv")
    assert "fiber" not in (tmp_path / "p.csv").read_text()


@pytest.mark.parametrize(
    "entry, match",
    [
        ({"robot": 1, "x": 1, "y": 2, "fiber": 3}, "fiber: expected a fiber name"),
        ({"robot": 1, "x": 1, "y": 2, "fiber": " boss"}, "fiber: expected a fiber name"),
        ({"robot": 1, "x": 1, "y": 2, "fibre": "boss"}, "unknown key"),
    ],
)
def test_bad_fiber_values(entry, match):
    with pytest.raises(TargetsError, match=match):
        parse_json(json.dumps([entry]))


@settings(max_examples=60, deadline=None)
@given(
    bx=st.floats(1.0, 20.0),
    by=st.floats(-3.0, 3.0),
    alpha=st.floats(0.0, 2 * np.pi - 1e-6),
    beta=st.floats(0.05, np.pi - 0.05),
)
def test_inverse_fiber_round_trip(demo_layout, bx, by, alpha, beta):
    arr = demo_layout.arrays
    n = arr.ids.size
    q = np.tile([alpha, beta], (n, 1))
    off = np.array([bx, by])
    xy = kin.fiber_xy(arr, q, off)
    back, ok = kin.inverse_fiber(arr, xy, off, branch=None)
    # some poses need beta outside [0, 180] for this offset: then no branch is allowed
    assert np.all(kin.within_limits(arr, back[ok]))
    assert np.allclose(kin.fiber_xy(arr, back[ok], off), xy[ok], atol=1e-9)
    shift = np.arctan2(by, bx)
    if 0 <= beta + shift <= np.pi and 0 <= beta <= np.pi:
        assert ok.all()


def test_fiber_xy_is_the_plain_fiber_on_the_axis(demo_layout):
    arr = demo_layout.arrays
    q = kin.random_angles(arr, np.random.default_rng(3))
    assert np.allclose(kin.fiber_xy(arr, q, np.column_stack([arr.beta_len, 0 * arr.beta_len])),
                       kin.fiber(arr, q), atol=1e-12)  # fmt: skip
