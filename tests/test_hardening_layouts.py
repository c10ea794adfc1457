"""Issue 11: layouts whose start configuration collides are bad input (exit 2, one line)."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from astrobot_mnf.errors import InputError, LayoutError
from astrobot_mnf.layout import (
    GEOMETRIES,
    HexSpec,
    Layout,
    Obstacle,
    generate_hex,
    layout_to_dict,
    load_layout,
    preset_layout,
    save_layout,
)
from astrobot_mnf.layout.checks import check_start, start_collisions
from astrobot_mnf.layout.hexgrid import axial_to_xy, hex_sites
from tests.hardening_support import assert_one_line_error, cli

G = GEOMETRIES["sdss-v"]


def _grid(pitch, rings=1, geom=G, rotation=0.0, **kw) -> Layout:
    """A hex grid built without generate_hex's checks (what a hand-made file can hold)."""
    xy = axial_to_xy(hex_sites(rings), pitch, rotation)
    robots = tuple(geom.to_robot(k, x, y) for k, (x, y) in enumerate(xy.tolist()))
    return Layout(robots=robots, pitch=pitch, **kw)


def test_layout_hex_with_colliding_fold_is_exit_2(capsys, tmp_path):
    out = tmp_path / "p.json"
    rc, _, err = cli(capsys, "layout", "hex", "--rings", "2", "--pitch", "15", "-o", out)
    assert_one_line_error(rc, err, "start configuration collides", "robots 0", "and 1")
    assert not out.exists()


def test_run_on_colliding_layout_file_is_exit_2(capsys, tmp_path):
    path = tmp_path / "p.json"
    save_layout(_grid(15.0, rings=2), path)
    rc, out, err = cli(capsys, "run", path)
    assert_one_line_error(rc, err, str(path), "overlap", "folded")
    assert out == ""
    rc, _, err = cli(capsys, "layout", "info", path)
    assert_one_line_error(rc, err, "collides")


def test_buffer_that_makes_the_fold_collide_is_exit_2(capsys):
    rc, _, err = cli(capsys, "demo-19", "--buffer", "2")
    assert_one_line_error(rc, err, "2 mm buffer", "reduce --buffer")


def test_offline_robot_parked_onto_a_neighbour(capsys, tmp_path):
    lay = preset_layout("demo-19")
    robots = list(lay.robots)
    # robot 0 parked with its beta arm stretched towards robot 1 (22.4 mm away)
    robots[0] = dataclasses.replace(robots[0], offline=True, offline_angles=(0.0, 0.0))
    bad = dataclasses.replace(lay, robots=tuple(robots))
    cols = start_collisions(bad)
    assert cols and cols[0].robot == 0
    with pytest.raises(LayoutError, match=r"robots 0 \(offline\)"):
        check_start(bad)
    path = tmp_path / "off.json"
    save_layout(bad, path)
    rc, _, err = cli(capsys, "run", path)
    assert_one_line_error(rc, err, "offline")


def test_fiducial_on_a_folded_robot(tmp_path):
    lay = _grid(22.4)
    # beside robot 0's base, clear of the base rule but on its folded beta arm
    bad = dataclasses.replace(lay, obstacles=(Obstacle.disc(7, -9.0, 0.0, 1.0),))
    with pytest.raises(LayoutError, match="fiducial 7"):
        check_start(bad)


def test_field_boundary_through_the_folded_robots(capsys, tmp_path):
    bad = _grid(22.4, field_radius=25.0)
    with pytest.raises(LayoutError, match="field boundary"):
        check_start(bad)
    path = tmp_path / "fr.json"
    save_layout(bad, path)
    rc, _, err = cli(capsys, "targets", "random", path, "-o", tmp_path / "t.json")
    assert_one_line_error(rc, err, "boundary")


def test_presets_start_clean():
    for name in ("demo-19", "sdss-v-like", "moons-like", "desi-petal-like"):
        assert start_collisions(preset_layout(name)) == [], name


@settings(max_examples=25, deadline=None)
@given(pitch=st.floats(10.0, 30.0), rot=st.sampled_from([0.0, 17.0]))
def test_hex_and_loader_agree_on_the_pitch(tmp_path_factory, pitch, rot):
    """generate_hex accepts a pitch exactly when the loader + start check accept its grid."""
    try:
        generate_hex(HexSpec(G, pitch, rings=1, rotation=rot))
        hex_ok = True
    except InputError:
        hex_ok = False
    xy = axial_to_xy(hex_sites(1), pitch, rot)
    path = tmp_path_factory.mktemp("p") / "l.json"
    try:
        robots = tuple(G.to_robot(k, x, y) for k, (x, y) in enumerate(xy.tolist()))
        save_layout(Layout(robots=robots, pitch=pitch), path)
        check_start(load_layout(path))
        loader_ok = True
    except InputError:
        loader_ok = False
    assert hex_ok == loader_ok, pitch
    if pitch >= 2 * G.alpha_len:
        assert hex_ok == (not start_collisions(_grid(pitch, rotation=rot)))
    else:
        assert not hex_ok


def test_base_rule_is_the_sum_of_alpha_arms(demo_layout):
    doc = layout_to_dict(demo_layout)
    # 14 mm: above the longer alpha arm (the old loader rule) but under two of them
    doc["robots"][1]["x"] = doc["robots"][0]["x"] + 14.0
    doc["robots"][1]["y"] = doc["robots"][0]["y"]
    from astrobot_mnf.layout import layout_from_dict

    with pytest.raises(LayoutError, match="overlaps"):
        layout_from_dict(doc)
    with pytest.raises(InputError, match="smaller than two alpha arms"):
        HexSpec(G, 14.0, rings=1)
    assert math.isclose(2 * G.alpha_len, 14.8)


def test_huge_robot_id_is_one_line(capsys, tmp_path, demo_layout):
    import json

    doc = layout_to_dict(demo_layout)
    doc["robots"][0]["id"] = 2**70
    path = tmp_path / "big.json"
    path.write_text(json.dumps(doc))
    rc, _, err = cli(capsys, "layout", "info", path)
    assert_one_line_error(rc, err, "out of range")
