"""Issue 26 item 15: output that makes no sense.

Physically meaningless settings and coordinates are refused at the boundary in one
line naming the setting, the range and the user's own units; undefined numbers
(an overflowed bound, the coverage of a layout without an online robot) are
reported as n/a, never as a false 0 % or a NaN with numpy warnings.
"""

from __future__ import annotations

import json
import math
import warnings

import pytest

from astrobot_mnf.coordination import RunConfig
from astrobot_mnf.errors import InputError, LayoutError
from astrobot_mnf.layout import GEOMETRIES, HexSpec, Robot, preset_layout
from astrobot_mnf.layout.io import layout_from_dict, layout_to_dict
from astrobot_mnf.layout.parts import Capsule
from astrobot_mnf.layout.workspace import coverage
from tests.hardening_support import assert_one_line_error, cli


# --- speed_deg_s and step_deg --------------------------------------------------
@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"speed_deg_s": 1e-300}, "speed_deg_s: must be from 0.001 to 10000 deg/s"),
        ({"speed_deg_s": 9.99e-4}, "speed_deg_s: must be from 0.001 to 10000 deg/s"),
        ({"speed_deg_s": 1e300}, "speed_deg_s: must be from 0.001 to 10000 deg/s"),
        ({"step_deg": 1e-9}, "step_deg: must be from 0.001 to 10 deg per step"),
        ({"step_deg": 10.5}, "step_deg: must be from 0.001 to 10 deg per step"),
        ({"speed_deg_s": math.inf}, "speed_deg_s: must be a finite number > 0"),
    ],
)
def test_speed_and_step_ranges(kw, needle):
    with pytest.raises(InputError, match=needle):
        RunConfig(**kw)


def test_speed_and_step_range_ends_are_accepted():
    for speed in (1e-3, 1e4):
        for step in (1e-3, 10.0):
            assert RunConfig(speed_deg_s=speed, step_deg=step).dt == step / speed


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--speed", "1e-300"], "speed_deg_s: must be from 0.001 to 10000 deg/s, got 1e-300"),
        (["--step", "1e-9"], "step_deg: must be from 0.001 to 10 deg per step"),
        (["--set", "speed_deg_s=1e5"], "speed_deg_s: must be from 0.001 to 10000 deg/s"),
    ],
)
def test_run_refuses_absurd_speed_and_step(argv, needle, capsys, tmp_path):
    rc, out, err = cli(capsys, "run", "demo-19", *argv, "--out", tmp_path / "r.h5")
    assert_one_line_error(rc, err, needle)
    assert not out and not (tmp_path / "r.h5").exists()


# --- assign: overflowed bound, empty catalog -----------------------------------
@pytest.fixture
def catalog_files(tmp_path):
    import astrobot_mnf.assignment as asn

    cat = asn.random_catalog(preset_layout("demo-19"), 40, seed=1)
    asn.save_catalog(cat, tmp_path / "c.csv")
    lines = (tmp_path / "c.csv").read_text().splitlines()
    head, rows = lines[0], lines[1:]
    col = head.split(",").index("weight")
    big = []
    for row in rows:
        cells = row.split(",")
        cells[col] = "1e308"  # finite weights whose sum overflows
        big.append(",".join(cells))
    (tmp_path / "big.csv").write_text("\n".join([head, *big]) + "\n")
    (tmp_path / "empty.csv").write_text("id,x,y,weight\n")
    return tmp_path


def test_weights_whose_sum_overflows_are_refused(catalog_files, capsys):
    # every weight is finite, their sum is not: the bound and the gap could not be told
    t = catalog_files
    for extra in ((), ("--json",)):
        rc, out, err = cli(
            capsys, "assign", "demo-19", t / "big.csv", "-o", t / "a.csv", "--no-plan", *extra
        )
        assert_one_line_error(rc, err, "big.csv", "weights sum to more than a float holds")
        assert not (t / "a.csv").exists()


def test_the_catalog_reader_refuses_an_overflowing_weight_sum(catalog_files):
    import astrobot_mnf.assignment as asn
    from astrobot_mnf.errors import InputError

    with pytest.raises(InputError, match="priority classes"):
        asn.load_catalog(catalog_files / "big.csv")


def test_assign_finite_bound_unchanged(catalog_files, capsys):
    t = catalog_files
    rc, out, _ = cli(capsys, "assign", "demo-19", t / "c.csv", "-o", t / "a.csv", "--no-plan")
    line = next(ln for ln in out.splitlines() if ln.startswith("assigned"))
    assert rc == 0 and "n/a" not in line and "% to the proven bound" in line


def test_assign_refuses_an_empty_catalog(catalog_files, capsys):
    t = catalog_files
    rc, out, err = cli(capsys, "assign", "demo-19", t / "empty.csv", "-o", t / "a.csv")
    assert_one_line_error(rc, err, "empty.csv", "no targets")
    assert "nan" not in out and not (t / "a.csv").exists()


# --- layout coordinates, lengths and angles ------------------------------------
def _doc():
    return layout_to_dict(preset_layout("demo-19"))


def _robot_default(key, value):
    def edit(d):
        d["robot_defaults"][key] = value

    return edit


def _robot0(key, value):
    def edit(d):
        d["robots"][0][key] = value

    return edit


def _obstacle(key, value):
    def edit(d):
        d["obstacles"][0][key] = value

    return edit


def _top(key, value):
    def edit(d):
        d[key] = value

    return edit


@pytest.mark.parametrize(
    "edit, needle",
    [
        (_robot0("x", 1e308), "$.robots[0].x: 1e+308 mm is out of range (at most 100000 mm"),
        (_robot0("y", -2e5), "$.robots[0].y: -200000 mm is out of range"),
        (_robot_default("beta_len", 1e6), "$.robot_defaults.beta_len: 1e+06 mm is out of range"),
        (_robot_default("alpha_len", 2e4), "$.robot_defaults.alpha_len: 20000 mm"),
        (
            _robot_default("beta_collision", {"start": 0, "end": 1e300, "radius": 2}),
            "$.robot_defaults.beta_collision.end: 1e+300 mm is out of range",
        ),
        (_robot0("fibers", {"apogee": [1e7, 1.0]}), "fibers: 1e+07 mm is out of range"),
        (_obstacle("x", 1e200), "$.obstacles[0].x: 1e+200 mm is out of range"),
        (_obstacle("radius", 1e5), "$.obstacles[0].radius: 100000 mm is out of range"),
        (_top("field_radius", 1e300), "$.field_radius: 1e+300 mm is out of range"),
        (_top("pitch", 1e9), "$.pitch: 1e+09 mm is out of range"),
    ],
)
def test_layout_loader_bounds_lengths(edit, needle):
    d = _doc()
    edit(d)
    with pytest.raises(LayoutError) as exc:
        layout_from_dict(d)
    assert needle in str(exc.value)


def test_layout_file_with_absurd_coordinates_is_refused(tmp_path, capsys):
    d = _doc()
    d["robots"][3]["x"] = 1e308
    (tmp_path / "far.json").write_text(json.dumps(d))
    rc, _, err = cli(capsys, "layout", "info", tmp_path / "far.json")
    assert_one_line_error(rc, err, "far.json", "$.robots[3].x", "mm is out of range")


@pytest.mark.parametrize(
    "limits, needle",
    [
        ([0, 720], "$.robot_defaults.alpha_limits: joint range [0, 720] deg is over 360 deg"),
        ([-200, 200.5], "joint range [-200, 200.5] deg is over 360 deg"),
    ],
)
def test_angle_messages_quote_the_files_degrees(limits, needle):
    d = _doc()
    d["robot_defaults"]["alpha_limits"] = limits
    with pytest.raises(LayoutError) as exc:
        layout_from_dict(d)
    assert needle in str(exc.value) and "12.566" not in str(exc.value)


def test_full_turn_is_still_accepted():
    d = _doc()
    d["robot_defaults"]["alpha_limits"] = [-180, 180]
    assert layout_from_dict(d).n_robots == 19


def test_robot_api_range_message_in_degrees():
    cap = Capsule(0.0, 14.73, 2.0)
    kw = dict(id=0, x=0.0, y=0.0, alpha_len=7.4, beta_len=15.0, fold=(0.0, math.pi))
    with pytest.raises(LayoutError, match=r"wider than 360 deg: \[0, 720\] deg"):
        Robot(**kw, alpha_limits=(0.0, 4 * math.pi), beta_limits=(0.0, math.pi), beta_collision=cap)
    with pytest.raises(LayoutError, match="x: 1e"):
        Robot(
            **{**kw, "x": 1e300},
            alpha_limits=(0.0, 2 * math.pi),
            beta_limits=(0.0, math.pi),
            beta_collision=cap,
        )


# --- layout hex ------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--sector", "nan", "5"], "sector: must be two finite angles"),
        (["--sector", "0", "inf"], "sector: must be two finite angles"),
        (["--rotation", "nan"], "rotation: must be a finite number"),
        (["--pitch", "1e6"], "pitch: 1e+06 mm is out of range"),
        (["--rings", "200", "--pitch", "600"], "rings/pitch: 200 rings at a 600 mm pitch"),
    ],
)
def test_layout_hex_refuses_non_finite_and_absurd_options(argv, needle, capsys, tmp_path):
    rings = [] if "--rings" in argv else ["--rings", "2"]
    rc, _, err = cli(capsys, "layout", "hex", *rings, *argv, "-o", tmp_path / "h.json")
    assert_one_line_error(rc, err, needle)
    assert not (tmp_path / "h.json").exists()


def test_hexspec_sector_validation():
    with pytest.raises(InputError, match="sector"):
        HexSpec(GEOMETRIES["desi"], 10.4, rings=3, sector=(math.nan, 5.0))
    assert HexSpec(GEOMETRIES["desi"], 10.4, rings=3, sector=(350.0, 10.0)).sector == (350.0, 10.0)


# --- coverage of degenerate layouts --------------------------------------------
def _subset(n_robots: int, offline: bool = False):
    d = _doc()
    d["robots"] = d["robots"][:n_robots]
    d["obstacles"] = []
    for r in d["robots"]:
        r["offline"] = offline
    return layout_from_dict(d)


def test_one_robot_coverage_is_its_reach_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cov = coverage(_subset(1))
    # no field radius: the field is the robot's reach disc, 88.5 % of it its annulus
    assert cov.field_area == pytest.approx(math.pi * 22.4**2, rel=0.01)
    assert cov.fractions[1] == pytest.approx(1 - (7.6 / 22.4) ** 2, abs=0.02)
    assert cov.fractions[2] == 0.0 and cov.overlap_neighbours_mean == 0.0


def test_collinear_robots_coverage_is_defined():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cov = coverage(_subset(2))
    assert cov.field_area > 0 and 0.5 < cov.fractions[1] <= 1 and cov.fractions[2] > 0


def test_all_offline_coverage_is_zero_and_means_none(capsys, tmp_path):
    lay = _subset(19, offline=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cov = coverage(lay)
    assert cov.fractions == {1: 0.0, 2: 0.0, 3: 0.0}
    assert cov.patrol_area_mean is None and cov.overlap_fraction_mean is None
    d = layout_to_dict(lay)
    (tmp_path / "off.json").write_text(json.dumps(d))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc, out, err = cli(capsys, "layout", "info", tmp_path / "off.json")
    assert rc == 0 and not err, err
    assert "nan" not in out and "overlap_fraction_mean      n/a" in out
    rc, out, _ = cli(capsys, "layout", "info", tmp_path / "off.json", "--json")
    assert rc == 0 and json.loads(out)["overlap_fraction_mean"] is None


def test_one_robot_layout_info_has_no_zero_coverage(capsys, tmp_path):
    (tmp_path / "one.json").write_text(json.dumps(layout_to_dict(_subset(1))))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc, out, err = cli(capsys, "layout", "info", tmp_path / "one.json")
    assert rc == 0 and not err
    line = next(ln for ln in out.splitlines() if "coverage" in ln)
    assert ">=1 robots 0.0%" not in line
