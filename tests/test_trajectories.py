"""Trajectory export: RDP, union-grid sampling, timing, local checks, shortening, export."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import astrobot_mnf as am
from astrobot_mnf.collision import verify
from astrobot_mnf.collision.pairs import robots_in_collision
from astrobot_mnf.errors import InputError
from astrobot_mnf.trajectories import (
    ShortenConfig,
    build_trajectories,
    check_timing,
    lower_bound_s,
    rdp,
    read_json,
    read_trajectories,
    sample_knots,
    shorten,
    union_times,
    write_json,
    write_trajectories,
)
from astrobot_mnf.trajectories.localcheck import LocalCheck
from astrobot_mnf.trajectories.shortcut import straight
from astrobot_mnf.trajectories.timing import blend_deviation
from tests.conftest import run_cli

# -- rdp ------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-5, 5), min_size=2, max_size=60),
    st.floats(0.0, 1.0),
)
def test_rdp_within_tolerance_at_every_time(ys, tol):
    t = np.cumsum(np.r_[0.0, np.linspace(0.5, 1.5, len(ys) - 1)])
    y = np.asarray(ys)
    keep = rdp(t, y, tol)
    assert keep[0] == 0 and keep[-1] == len(y) - 1 and (np.diff(keep) > 0).all()
    # the deviation is piecewise linear between samples: checking samples is enough
    assert np.abs(np.interp(t, t[keep], y[keep]) - y).max() <= tol + 1e-12
    slopes = np.abs(np.diff(y) / np.diff(t))
    kept = np.abs(np.diff(y[keep]) / np.diff(t[keep]))
    assert kept.max(initial=0) <= slopes.max(initial=0) + 1e-9  # never faster


def test_rdp_zero_tolerance_keeps_corners_only():
    t = np.arange(7.0)
    y = np.array([0, 1, 2, 3, 3, 3, 1.0])
    assert rdp(t, y, 0.0).tolist() == [0, 3, 5, 6]
    assert rdp(t, y, 10.0).tolist() == [0, 6]


@pytest.mark.parametrize(
    "t, y, tol",
    [([0, 2, 1], [0, 1, 2], 0.1), ([0, 1, 2], [0, 1, 2], -1.0), ([0, 1], [0, 1, 2], 0.1)],
)
def test_rdp_bad_input(t, y, tol):
    with pytest.raises(InputError):
        rdp(t, y, tol)


# -- sampling -------------------------------------------------------------------


def test_union_grid_is_the_knot_motion():
    knots = [
        [np.array([[0, 0.0], [2, 1.0], [4, 1.0]]), np.array([[0, 1.0], [3, 0.0], [4, 0.0]])],
        [np.array([[0, 0.5], [4, 0.5]]), np.array([[0, 0.0], [1, 0.2], [4, 0.5]])],
    ]
    t, traj = sample_knots(knots)
    assert t.tolist() == [0, 1, 2, 3, 4] and traj.shape == (5, 2, 2)
    assert union_times(knots).tolist() == t.tolist()
    # linear interpolation of the samples at any time equals the knots' own motion
    fine = np.linspace(0, 4, 81)
    for i in range(2):
        for j in range(2):
            k = knots[i][j]
            assert np.allclose(np.interp(fine, t, traj[:, i, j]), np.interp(fine, k[:, 0], k[:, 1]))


def test_sample_knots_bad_input():
    with pytest.raises(InputError):
        sample_knots([[np.array([[0, 0.0], [0, 1.0]]), np.array([[0, 0.0]])]])
    with pytest.raises(InputError):
        sample_knots([[np.array([[0, 0.0]])]])


# -- timing ---------------------------------------------------------------------


def test_check_timing_speed_and_monotone():
    ok = [[np.array([[0, 0.0], [1, np.radians(30)]]), np.array([[0, 0.0], [1, 0.0]])]]
    assert check_timing(ok, 30.0).ok
    fast = [[np.array([[0, 0.0], [1, np.radians(31)]]), np.array([[0, 0.0], [1, 0.0]])]]
    r = check_timing(fast, 30.0)
    assert not r.ok and r.max_speed_deg_s == pytest.approx(31)
    back = [[np.array([[0, 0.0], [1, 0.1], [0.5, 0.2]]), np.array([[0, 0.0], [1, 0.0]])]]
    assert not check_timing(back, 30.0).monotone
    with pytest.raises(InputError):
        check_timing(ok, 30.0, accel_deg_s2=-1)


def test_blend_deviation_of_a_start_stop_move():
    # rest -> 10 units/s -> rest: two blends of dv = 10, deviation dv^2 / (8 a)
    k = np.array([[0.0, 0.0], [2.0, 20.0]])
    dev, fit = blend_deviation(k, 100.0)
    assert dev == pytest.approx(100 / 800) and fit
    assert not blend_deviation(k, 2.0)[1]  # blends of 5 s do not fit a 2 s segment


def test_lower_bound():
    fold = np.zeros((2, 2))
    goal = np.radians([[30.0, -60.0], [10.0, 5.0]])
    assert lower_bound_s(fold, goal, 30.0) == pytest.approx(2.0)


# -- straight moves and the local check -----------------------------------------


def test_straight_moves_at_most_one_step():
    p0, p1 = np.array([0.0, 1.0]), np.array([0.35, 0.9])
    for indep in (True, False):
        s = straight(p0, p1, 0.1, indep)
        steps = np.abs(np.diff(np.vstack([p0, s]), axis=0))
        assert len(s) == 4 and np.allclose(s[-1], p1) and steps.max() <= 0.1 + 1e-12


@pytest.fixture(scope="module")
def demo_field():
    layout = am.load_layout("demo-19")
    return layout, am.plan(layout, am.random_targets(layout, seed=4))


def test_local_check_rejects_a_collision_and_accepts_no_change(demo_field):
    layout, res = demo_field
    model = am.collision_model(layout)
    traj = np.ascontiguousarray(res.paths, dtype=float)
    check = LocalCheck(model, traj)
    i = int(model.rr_pairs[0, 0])
    assert check.ok(i, 1, traj[1:, i].copy())  # the plan itself is certified
    hits = []
    for a in np.linspace(-np.pi, np.pi, 24):
        for b in np.linspace(0, np.pi, 12):
            q = traj[-1].copy()
            q[i] = (a, b)
            if robots_in_collision(model, q)[i]:
                hits.append((a, b))
    assert hits, "no colliding pose found"
    bad = np.repeat(np.array(hits[:1]), len(traj), axis=0)
    assert not check.ok(i, 0, bad)


# -- shortening and export ------------------------------------------------------


def test_shorten_never_longer_and_verified(demo_field):
    layout, res = demo_field
    model = am.collision_model(layout)
    s = shorten(model, res.paths, np.radians(res.config.step_deg), res.dt, ShortenConfig())
    assert s.steps_after <= s.steps_before and s.goal_steps <= s.steps_after
    assert np.allclose(s.paths[0], res.paths[0]) and np.allclose(s.paths[-1], res.paths[-1])
    assert np.abs(np.diff(s.paths, axis=0)).max() <= np.radians(res.config.step_deg) + 1e-12
    assert verify(model, s.paths).ok


def test_shorten_bad_input(demo_field):
    layout, res = demo_field
    model = am.collision_model(layout)
    with pytest.raises(InputError):
        shorten(model, res.paths[:, :3], 0.01, 0.1)
    with pytest.raises(InputError):
        shorten(model, res.paths * 10, np.radians(1.0), 0.1)  # faster than the step
    with pytest.raises(InputError):
        ShortenConfig(max_tries=-1)


def test_build_export_round_trip(demo_field, tmp_path):
    layout, res = demo_field
    tr = build_trajectories(res)
    r = tr.report
    assert r["verified"] and r["collisions"] == 0 and r["timing"]["ok"]
    assert r["ratio"] <= r["raw_ratio"] + 1e-12 and r["ratio"] >= 1.0 - 1e-9
    assert r["points_per_joint"]["median"] >= 2
    # start and end exact, every joint from t = 0 to the motion time
    for robot, i in zip(tr.knots, range(len(tr.knots)), strict=True):
        for j, k in enumerate(robot):
            assert k[0, 0] == 0.0 and k[-1, 0] == pytest.approx(r["motion_time_s"])
            assert k[0, 1] == pytest.approx(res.paths[0, i, j])
            assert k[-1, 1] == pytest.approx(res.paths[-1, i, j])
    # the JSON read back is verified collision-free again, as executed
    path = tmp_path / "t.json"
    write_json(path, tr)
    data = json.loads(path.read_text())
    first = data[str(int(layout.robots[0].id))]
    assert set(first) == {"alpha", "beta"} and len(first["alpha"][0]) == 2
    ids, knots = read_json(path)
    assert ids.tolist() == [int(x) for x in tr.robot_ids]
    _, traj = sample_knots(knots)
    assert verify(am.collision_model(layout), traj).ok
    with h5py.File(tmp_path / "t.h5", "w") as f:
        write_trajectories(f.create_group("trajectories"), tr)
    with h5py.File(tmp_path / "t.h5") as f:
        back = read_trajectories(f["trajectories"])
    assert back.report == json.loads(json.dumps(r))
    for a, b in zip(back.knots, tr.knots, strict=True):
        assert all(np.allclose(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.slow
def test_build_with_tolerance_and_accel(demo_field):
    _, res = demo_field
    loose = build_trajectories(res, tolerance_deg=1.0, shorten_motion=False).report
    tight = build_trajectories(res, tolerance_deg=0.0, shorten_motion=False).report
    assert loose["points_per_joint"]["max"] <= tight["points_per_joint"]["max"]
    assert tight["verified"] and tight["ratio"] == pytest.approx(tight["raw_ratio"])
    acc = build_trajectories(res, accel_deg_s2=600.0).report
    assert acc["timing"]["accel_limit_deg_s2"] == 600.0 and acc["extra_buffer_mm"] > 0
    with pytest.raises(InputError):
        build_trajectories(res, tolerance_deg=-0.1)


def test_read_json_bad_file(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text('{"3": {"alpha": [[1, 2]]}}')
    with pytest.raises(InputError):
        read_json(p)
    p.write_text("[]")
    with pytest.raises(InputError):
        read_json(p)


# -- CLI ------------------------------------------------------------------------


@pytest.mark.slow
def test_cli_run_trajectories(tmp_path):
    out, h5 = tmp_path / "t.json", tmp_path / "r.h5"
    proc = run_cli("demo-19", "--seed", "4", "--json", "--trajectories", out, "--out", h5)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)["trajectories"]
    assert s["verified"] and s["file"] == str(out) and s["tolerance_deg"] == 0.1
    for key in ("points_per_joint", "motion_time_s", "lower_bound_s", "ratio", "min_clearance_mm"):
        assert key in s
    assert len(json.loads(out.read_text())) == 19
    with h5py.File(h5) as f:
        assert json.loads(f["trajectories"].attrs["report_json"])["verified"]


@pytest.mark.parametrize(
    "extra", [("--tolerance", "-1"), ("--accel", "0")], ids=["tolerance", "accel"]
)
def test_cli_trajectories_bad_options(tmp_path, extra):
    proc = run_cli("demo-19", "--trajectories", tmp_path / "t.json", *extra)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_cli_trajectories_bad_suffix(tmp_path):
    proc = run_cli("demo-19", "--trajectories", tmp_path / "t.txt")
    assert proc.returncode == 2 and "--trajectories" in proc.stderr


def test_an_unverified_trajectory_is_never_written(tmp_path):
    """demo-19 seed 1 at --accel 100 collides as executed (-0.41 mm): no file, exit 1,
    one line saying why; the verified plan still goes to --out, without trajectories."""
    import h5py

    t, out = tmp_path / "t.json", tmp_path / "r.h5"
    args = ["demo-19", "--seed", "1", "--accel", "100", "--trajectories", t, "--out", out]
    proc = run_cli(*args)
    assert proc.returncode == 1, proc.stderr
    assert not t.exists()
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith(f"astrobot-mnf: {t}: not written: ") and "--accel 100" in last
    with h5py.File(out) as f:
        assert "trajectories" not in f and f.attrs["format"]
    ok = run_cli("demo-19", "--seed", "1", "--trajectories", t, "--json")
    assert ok.returncode == 0 and t.exists()
    assert json.loads(ok.stdout)["trajectories"]["written"] is True
