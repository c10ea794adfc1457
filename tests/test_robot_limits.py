"""Per-robot joint speed and acceleration limits: the layout keys, the export that honours
them, and the checks of the exported motion against each robot's own limits."""

from __future__ import annotations

import dataclasses
import json
from argparse import Namespace

import numpy as np
import pytest

import astrobot_mnf as am
from astrobot_mnf.cli.trajectory_options import refusal
from astrobot_mnf.collision.cache import collision_model
from astrobot_mnf.coordination import RunConfig, run_random_field
from astrobot_mnf.errors import LayoutError
from astrobot_mnf.layout import layout_from_dict, layout_to_dict
from astrobot_mnf.trajectories import build_trajectories, check_timing, lower_bound_s
from astrobot_mnf.trajectories.timing import robot_limits
from tests.conftest import run_cli


@pytest.fixture(scope="module")
def demo():
    layout = am.load_layout("demo-19")
    res = run_random_field(collision_model(layout, 0.0), 1, RunConfig(seed=1))
    return layout, res


def _with(layout, robots: dict, defaults: dict | None = None):
    """``layout`` with ``robots`` {index: {key: value}} (and robot_defaults) added."""
    d = layout_to_dict(layout)
    for k, extra in robots.items():
        d["robots"][k].update(extra)
    d["robot_defaults"].update(defaults or {})
    return layout_from_dict(d)


def _export(res, layout, **kw):
    model = collision_model(layout, 0.0)
    return build_trajectories(dataclasses.replace(res, layout=layout), model, **kw)


def test_layout_keys_round_trip_and_arrays(demo):
    layout, _ = demo
    lay = _with(layout, {2: {"speed_alpha_deg_s": 12.5, "accel_deg_s2": 300}})
    r = lay.robots[2]
    assert (r.speed_alpha_deg_s, r.speed_beta_deg_s, r.accel_deg_s2) == (12.5, None, 300.0)
    assert np.isnan(lay.arrays.joint_speeds[0]).all() and lay.arrays.joint_speeds[2, 0] == 12.5
    assert lay.arrays.accel[2] == 300 and np.isnan(lay.arrays.accel[3])
    doc = layout_to_dict(lay)
    assert doc["robots"][2]["speed_alpha_deg_s"] == 12.5 and "accel_deg_s2" not in doc["robots"][1]
    assert layout_from_dict(json.loads(json.dumps(doc))) == lay
    # a layout without the keys writes none of them
    assert "speed_alpha_deg_s" not in json.dumps(layout_to_dict(layout))
    # the same value on every robot goes to robot_defaults
    every = _with(layout, {}, {"speed_beta_deg_s": 20.0})
    assert layout_to_dict(every)["robot_defaults"]["speed_beta_deg_s"] == 20.0
    speeds, accel = robot_limits(every, (30.0, 30.0), None)
    assert (speeds == [30.0, 20.0]).all() and accel is None


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("speed_alpha_deg_s", 0, "must be from 0.001 to 10000 deg/s (robot"),
        ("speed_beta_deg_s", 1e9, "must be from 0.001 to 10000 deg/s (robot"),
        ("accel_deg_s2", -5, "must be > 0 deg/s^2 (robot"),
        ("speed_alpha_deg_s", "fast", "expected a number"),
        ("accel_deg_s2", True, "expected a number"),
    ],
)
def test_bad_limits_are_refused_naming_robot_key_and_value(demo, key, value, message):
    layout, _ = demo
    with pytest.raises(LayoutError) as exc:
        _with(layout, {4: {key: value}})
    text = str(exc.value)
    assert f"$.robots[4].{key}" in text and message in text and repr(value) in text


def test_bad_limit_in_a_layout_file_one_line_exit_2(demo, tmp_path):
    layout, _ = demo
    d = layout_to_dict(layout)
    d["robots"][4]["speed_beta_deg_s"] = -1
    path = tmp_path / "slow.json"
    path.write_text(json.dumps(d))
    proc = run_cli(path, "--seed", "1")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    line = proc.stderr.strip()
    assert len(line.splitlines()) == 1 and "$.robots[4].speed_beta_deg_s" in line
    assert f"robot {layout.robots[4].id}" in line and "-1" in line


def test_limits_equal_to_the_run_export_exactly_as_without(demo):
    layout, res = demo
    base = _export(res, layout, accel_deg_s2=600.0)
    same = _with(layout, {}, {"speed_alpha_deg_s": 30.0, "speed_beta_deg_s": 30.0})
    per_robot = _export(res, same, accel_deg_s2=600.0)
    for a, b in zip(base.knots, per_robot.knots, strict=True):
        assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    own_accel = _export(res, _with(layout, {}, {"accel_deg_s2": 600.0}))
    assert own_accel.report["motion_time_s"] == base.report["motion_time_s"]
    assert own_accel.report["lower_bound_s"] == base.report["lower_bound_s"]


def test_a_slow_robot_is_timed_bounded_and_checked_with_its_own_limit(demo):
    layout, res = demo
    base = _export(res, layout)
    travel = np.degrees(np.abs(res.paths[-1] - res.paths[0]))
    k = int(travel[:, 0].argmax())  # the robot with the longest alpha move
    slow = _with(layout, {k: {"speed_alpha_deg_s": 10.0}})
    tr = _export(res, slow)
    r = tr.report
    assert r["verified"] and r["within_speed_limits"] and r["timing"]["ok"]
    # the lower bound is that robot's alpha travel at its own 10 deg/s
    assert r["lower_bound_s"] == pytest.approx(travel[k, 0] / 10.0)
    assert r["lower_bound_s"] > base.report["lower_bound_s"]
    assert r["motion_time_s"] >= r["lower_bound_s"] - 1e-9
    row = list(tr.robot_ids).index(layout.robots[k].id)
    knots = tr.knots[row][0]
    speed = np.degrees(np.abs(np.diff(knots[:, 1])) / np.diff(knots[:, 0]))
    assert speed.max() <= 10.0 * (1 + 1e-9) and speed.max() > 9.0
    # every other robot keeps its 30 deg/s: someone still moves faster than 10 deg/s
    assert r["timing"]["max_speed_deg_s"] > 10.5


def test_check_timing_uses_each_robots_own_limits():
    k = np.array([[0.0, 0.0], [1.0, np.radians(20.0)]])  # 20 deg/s
    assert check_timing([[k, k], [k, k]], [[30.0, 30.0], [20.0, 20.0]]).ok
    bad = check_timing([[k, k], [k, k]], [[30.0, 30.0], [20.0, 15.0]])
    assert not bad.ok and bad.max_speed_fraction == pytest.approx(20 / 15)
    # per-robot acceleration: inf is no limit; a finite one must fit the blends
    assert check_timing([[k, k]], 30.0, [np.inf]).ok
    tight = check_timing([[k, k], [k, k]], 30.0, [np.inf, 1.0])
    assert not tight.blends_fit and tight.accel_limit_deg_s2 == 1.0
    start, goal = np.zeros((2, 2)), np.radians([[90.0, 0.0], [30.0, 0.0]])
    assert lower_bound_s(start, goal, [[30.0, 30.0], [10.0, 30.0]]) == pytest.approx(3.0)
    assert lower_bound_s(start, goal, 30.0, [np.inf, 10.0]) == pytest.approx(2 * np.sqrt(3.0))
    with pytest.raises(am.InputError, match="accel_deg_s2"):
        lower_bound_s(start, goal, 30.0, [1.0, -1.0])


def test_a_joint_over_its_limit_is_refused_in_one_line():
    report = {
        "written": False,
        "within_speed_limits": False,
        "timing": {"max_speed_fraction": 1.5},
        "min_clearance_mm": 0.1,
    }
    line = refusal(Namespace(trajectories="t.json", accel=None), Namespace(report=report))
    assert "faster than its speed limit (1.5000x)" in line and "\n" not in line
