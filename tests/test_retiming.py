"""Faster executed motion: delayed direct moves, hardware speed limits, the common clock,
and the verification of exported motion (which must be able to fail)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import astrobot_mnf as am
from astrobot_mnf.collision import verify
from astrobot_mnf.collision.pairs import robots_in_collision
from astrobot_mnf.coordination import RunConfig
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout.model import JointRegion
from astrobot_mnf.trajectories import (
    build_trajectories,
    check_timing,
    executed_outcome,
    executed_paths,
    lower_bound_s,
    sample_knots,
    shorten,
)
from astrobot_mnf.trajectories.polyline import path_corners, polyline_move
from astrobot_mnf.trajectories.profiles import coarse_lags, delayed, fold_first, lag_orders
from astrobot_mnf.trajectories.timing import grid_times
from tests.conftest import run_cli

STEP = np.radians(1.0)


@pytest.mark.parametrize("delay", [(0, 0), (5, 0), (0, 7), (40, 3)])
def test_delayed_moves_reach_the_end_at_full_speed(delay):
    p0, p1 = np.radians([10.0, 20.0]), np.radians([-17.5, 150.0])
    move = delayed(p0, p1, STEP, delay)
    path = np.vstack([p0, move])
    assert np.array_equal(move[-1], p1)
    assert np.abs(np.diff(path, axis=0)).max() <= STEP + 1e-12
    steps = np.ceil(np.abs(p1 - p0) / STEP - 1e-9).astype(int)
    assert len(move) == max(steps[0] + delay[0], steps[1] + delay[1])
    # the lagging joint holds still for its delay, then never stops until it arrives
    for j in (0, 1):
        moving = np.abs(np.diff(path[:, j])) > 0
        assert not moving[: delay[j]].any() and moving[delay[j] : delay[j] + steps[j]].all()


def test_fold_first_and_lag_orders():
    p0, p1 = np.radians([100.0, 30.0]), np.radians([0.0, 180.0])
    f = fold_first(p0, p1, STEP, goal=200)
    # alpha (100 steps) waits for beta (150 steps) as far as 200 steps allow: 100
    assert len(f) == 200 and np.array_equal(f[99, 0], p0[0]) and f[100, 0] != p0[0]
    orders = lag_orders(p0, p1, STEP, finish=160)
    assert orders and all(o for o in orders)
    for lags in orders:  # every option ends before the finish, fastest first
        ends = [len(delayed(p0, p1, STEP, d)) for d in lags]
        assert max(ends) < 160 and ends == sorted(ends)


def test_coarse_lags_double_and_end_at_the_longest():
    assert coarse_lags(0) == [] and coarse_lags(1) == [0] and coarse_lags(2) == [0, 1]
    assert coarse_lags(20) == [0, 1, 2, 4, 8, 16, 19]


def test_shorten_makes_a_crawling_robot_direct():
    """A lone robot that crawls at half speed (others folded) becomes a direct move."""
    layout = am.load_layout("demo-19")
    model = am.collision_model(layout)
    fold = model.arrays.parked.copy()
    K = 301
    paths = np.repeat(fold[None], K, axis=0)
    paths[:, 0, 0] = fold[0, 0] + np.linspace(0, np.radians(150.0), K)  # 0.5 deg per step
    s = shorten(model, paths, STEP, 1 / 30)
    assert s.steps_before == 300 and s.steps_after == s.goal_steps == 150
    assert verify(model, s.paths).ok


def _two_crawlers():
    """demo-19 folded, robot 0 crawling 150 deg and the robot farthest from it 100 deg,
    both at half speed (0.5 deg per step): out of each other's reach."""
    layout = am.load_layout("demo-19")
    model = am.collision_model(layout)
    xy = np.array([(r.x, r.y) for r in layout.robots])
    far = int(np.argmax(np.hypot(*(xy - xy[0]).T)))
    fold = model.arrays.parked.copy()
    paths = np.repeat(fold[None], 301, axis=0)
    paths[:, 0, 0] = fold[0, 0] + np.linspace(0, np.radians(150.0), 301)
    paths[:201, far, 0] = fold[far, 0] + np.linspace(0, np.radians(100.0), 201)
    paths[201:, far, 0] = paths[200, far, 0]
    return model, paths, far


def test_shorten_with_lags_works_on_the_latest_weighted_finish():
    """With a lag the robot whose finish plus lag is latest is shortened, and a robot on
    time in that sense is left alone; without lags both become direct moves."""
    model, paths, far = _two_crawlers()
    plain = shorten(model, paths, STEP, 1 / 30)
    assert plain.steps_after == 150  # both direct: 150 and 100 steps
    lag = np.zeros(model.n_robots, dtype=int)
    lag[far] = 250  # the far robot needs 250 steps more after this plan
    s = shorten(model, paths, STEP, 1 / 30, lag=lag, goal_steps=350)
    finish = np.argmax(np.all(s.paths == s.paths[-1], axis=2), axis=0)
    assert finish[far] == 100  # 100 + 250 = the goal
    assert finish[0] == 300  # 300 + 0 is on time: still crawling
    assert s.late_robots == 0 and verify(model, s.paths).ok


@pytest.mark.parametrize(
    "lag, match",
    [(-1, "lag"), (0.5, "lag"), ("wrong shape", "lag")],
)
def test_shorten_refuses_bad_lags(lag, match):
    model, paths, _ = _two_crawlers()
    bad = np.full(model.n_robots, lag) if lag != "wrong shape" else np.zeros(3, dtype=int)
    with pytest.raises(InputError, match=match):
        shorten(model, paths, STEP, 1 / 30, lag=bad)
    with pytest.raises(InputError, match="goal_steps"):
        shorten(model, paths, STEP, 1 / 30, goal_steps=-2)


def test_shorten_a_plan_in_which_nothing_moves():
    model, paths, _ = _two_crawlers()
    still = np.repeat(paths[:1], 5, axis=0)
    s = shorten(model, still, STEP, 1 / 30)
    assert s.steps_after == 0 and s.late_robots == 0


def test_grid_times_common_clock():
    grid = np.zeros((5, 2, 2))
    grid[1:, 0, 0] = np.radians([1.0, 2.0, 2.0, 2.0])  # nothing moves in the last step
    grid[1:, 1, 1] = np.radians([1.0, 1.5, 2.0, 2.0])
    t, keep = grid_times(grid, 1 / 30, 30.0, 30.0)  # the plan's own speed: k * dt
    assert np.allclose(t, np.arange(5) / 30) and keep.tolist() == [0, 1, 2, 3, 4]
    t, keep = grid_times(grid, 1 / 30, [[30.0, 15.0], [30.0, 15.0]], 30.0)
    # step 1: beta 1 deg at 15 deg/s; step 2: alpha 1 deg at 30; step 3: beta 0.5 at 15
    assert np.allclose(t, [0, 1 / 15, 1 / 15 + 1 / 30, 1 / 15 + 1 / 30 + 1 / 30])
    assert keep.tolist() == [0, 1, 2, 3]
    t, keep = grid_times(grid, 1 / 30, 60.0, 30.0)  # faster hardware: half the time
    assert np.allclose(t, [0, 1 / 60, 2 / 60, 2.5 / 60])
    with pytest.raises(InputError, match="speed_deg_s"):
        grid_times(grid, 1 / 30, [[30.0, 0.0], [30.0, 15.0]], 30.0)


def test_lower_bound_per_joint_and_with_accel():
    start, goal = np.zeros((2, 2)), np.radians([[90.0, 10.0], [30.0, 120.0]])
    assert lower_bound_s(start, goal, 30.0) == pytest.approx(4.0)
    assert lower_bound_s(start, goal, [[30.0, 60.0], [30.0, 60.0]]) == pytest.approx(3.0)
    # trapezoid: 90 deg at 30 deg/s with 300 deg/s^2 takes 90/30 + 30/300 s
    assert lower_bound_s(start, goal[:1], 30.0, 300.0) == pytest.approx(3.1)
    # triangle: 10 deg with 10 deg/s^2 never reaches 30 deg/s: 2 sqrt(10 / 10) s
    assert lower_bound_s(start[:1], np.radians([[10.0, 0.0]]), 30.0, 10.0) == pytest.approx(2.0)


def test_check_timing_per_joint_limits_can_fail():
    k = np.array([[0.0, 0.0], [1.0, np.radians(20.0)]])  # 20 deg/s
    assert check_timing([[k, k]], [[30.0, 30.0]]).ok
    rep = check_timing([[k, k]], [[30.0, 10.0]])
    assert not rep.ok and rep.max_speed_fraction == pytest.approx(2.0)


@pytest.fixture(scope="module")
def demo_plan():
    layout = am.load_layout("demo-19")
    return layout, am.plan(layout, am.random_targets(layout, seed=4))


def test_export_honours_joint_speeds(demo_plan):
    layout, res = demo_plan
    base = build_trajectories(res)
    slow = res.config.with_values({"speed_beta_deg_s": 15.0})
    r = build_trajectories(dataclasses.replace(res, config=slow)).report
    assert r["verified"] and r["timing"]["ok"] and r["timing"]["max_speed_fraction"] <= 1 + 1e-9
    assert r["motion_time_s"] > base.report["motion_time_s"]
    assert r["lower_bound_s"] >= base.report["lower_bound_s"] and r["export_wall_s"] > 0
    assert base.report["ratio"] <= base.report["raw_ratio"] + 1e-12


def test_verification_of_exported_motion_fails_when_tampered(demo_plan):
    layout, res = demo_plan
    model = am.collision_model(layout)
    tr = build_trajectories(res)
    knots = [list(k) for k in tr.knots]
    _, traj = sample_knots(knots)
    assert verify(model, traj).ok
    # robot 0 stretched out into a neighbour's place for the whole motion
    q = traj[0].copy()
    pose = next(
        (a, b)
        for a in np.linspace(0, 2 * np.pi, 36, endpoint=False)
        for b in (0.0, 0.3)
        if robots_in_collision(model, np.vstack([[a, b], q[1:]]))[0]
    )
    t_end = knots[0][0][-1, 0]
    knots[0] = [np.array([[0.0, pose[j]], [t_end, pose[j]]]) for j in (0, 1)]
    _, bad = sample_knots(knots)
    assert not verify(model, bad).ok


@pytest.mark.parametrize(
    "setting", ["speed_alpha_deg_s=0", "speed_beta_deg_s=-3", "accel_deg_s2=nan"]
)
def test_bad_speed_settings_one_line_exit_2(setting):
    proc = run_cli("demo-19", "--set", setting)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and setting.split("=")[0] in proc.stderr


def test_config_speed_settings():
    cfg = RunConfig().with_values({"speed_alpha_deg_s": 20.0, "accel_deg_s2": 500.0})
    assert cfg.joint_speeds_deg_s == (20.0, 30.0) and cfg.accel_deg_s2 == 500.0
    assert RunConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    with pytest.raises(InputError, match="speed_alpha_deg_s"):
        RunConfig(speed_alpha_deg_s=1e9)


def test_plan_gives_the_plan_and_the_executed_motion(tmp_path):
    layout = am.load_layout("demo-19")
    res = am.plan(layout, am.random_targets(layout, seed=4), trajectories=True)
    tr = res.executed
    assert tr is not None and tr.report["verified"] and len(tr.robot_ids) == 19
    times, paths = executed_paths(res, tr)
    assert times[0] == 0 and times[-1] == pytest.approx(tr.report["motion_time_s"])
    assert np.allclose(paths[0], res.paths[0]) and np.allclose(paths[-1], res.paths[-1])
    assert verify(am.collision_model(layout), paths).ok  # a resampling of verified motion
    shown = executed_outcome(res, tr)
    assert shown.motion_time_s == pytest.approx(tr.report["motion_time_s"])
    assert shown.motion_time_s <= res.motion_time_s + 1e-9
    am.save(res, tmp_path / "r.h5")
    back = am.load_result(tmp_path / "r.h5")
    assert back.executed is not None and back.executed.report == json.loads(json.dumps(tr.report))
    assert np.allclose(back.paths, res.paths, atol=1e-6)  # ``paths`` stays the raw plan
    import h5py

    with h5py.File(tmp_path / "r.h5") as f:
        motion = json.loads(f.attrs["motion_json"])
    assert "raw plan" in motion["paths"] and "executed" in motion["trajectories"]
    am.plot(res, tmp_path / "r.png")
    assert (tmp_path / "r.png").stat().st_size > 0


def test_cli_plots_the_executed_motion(tmp_path):
    t, png = tmp_path / "t.json", tmp_path / "p.png"
    proc = run_cli("demo-19", "--seed", "4", "--trajectories", t, "--plot", png, "--json")
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)["trajectories"]
    assert r["written"] and r["export_wall_s"] > 0 and png.stat().st_size > 0
    assert r["ratio"] <= r["raw_ratio"] + 1e-12 and r["points_per_joint"]["median"] <= 10


def _wiggling_path(k: int = 601) -> np.ndarray:
    """(k, 2) deg: alpha 0 -> 150 forward 0.9, back 0.4 deg per step in turn; beta
    dips from 180 to 160 deg while alpha passes 35-115 deg (around a region)."""
    alpha = np.zeros(k)
    alpha[1:] = np.cumsum(np.where(np.arange(k - 1) % 2 == 0, 0.9, -0.4))
    alpha *= 150.0 / alpha[-1]
    dip = np.clip(np.minimum(alpha - 35.0, 115.0 - alpha) / 25.0, 0.0, 1.0)
    return np.stack([alpha, 180.0 - 20.0 * dip], axis=1)


def test_path_corners_drop_the_wiggles_and_keep_the_detour():
    path = np.radians(_wiggling_path())
    idx = path_corners(path, np.radians(5.0))
    assert idx[0] == 0 and idx[-1] == len(path) - 1 and 4 <= len(idx) <= 8
    assert np.degrees(path[idx, 1]).min() == pytest.approx(160.0)  # the dip is kept
    assert len(path_corners(path, np.radians(25.0))) == 2  # the dip is within 25 deg
    move = polyline_move(path, idx, STEP, False)
    full = np.vstack([path[:1], move])
    assert np.array_equal(move[-1], path[-1])
    assert np.abs(np.diff(full, axis=0)).max() <= STEP * (1 + 1e-9)
    assert len(move) <= 150 + len(idx)  # full speed: the travel, not the 600 steps
    with pytest.raises(InputError, match="tol"):
        path_corners(path, -1.0)


def test_shorten_takes_a_wiggling_robot_along_its_simplified_path():
    """No direct move passes the region across robot 0's straight way; its wiggling,
    crawling plan around it becomes a full-speed move near the lower bound."""
    layout = am.load_layout("demo-19")
    fa, fb = np.degrees(layout.robots[0].fold)
    assert fb == pytest.approx(180.0)
    box = ((65.0, 170.0), (85.0, 170.0), (85.0, 200.0), (65.0, 200.0))
    region = JointRegion(polygon=tuple((np.radians(fa + a), np.radians(b)) for a, b in box))
    robots = (dataclasses.replace(layout.robots[0], forbidden=(region,)), *layout.robots[1:])
    model = am.collision_model(dataclasses.replace(layout, robots=robots))
    fold = model.arrays.parked.copy()
    paths = np.repeat(fold[None], 601, axis=0)
    paths[:, 0] = np.radians(_wiggling_path() + [fa, 0.0])
    assert verify(model, paths).ok
    s = shorten(model, paths, STEP, 1 / 30)
    assert s.goal_steps == 150 and s.steps_after <= 155 < s.steps_before
    assert s.tried <= 40  # tails and windows alone need about 200 tries here
    assert verify(model, s.paths).ok


def test_a_path_of_one_sample_gives_no_polyline_move():
    # a robot that stands still (one sample left of its path) has nothing to simplify
    from astrobot_mnf.trajectories.polyline import polyline_candidates, polyline_move

    one = np.zeros((1, 2))
    assert polyline_move(one, np.array([0]), 0.01, False).shape == (0, 2)
    assert polyline_candidates(one, 0.01, 10) == []
