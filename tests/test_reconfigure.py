"""Direct reconfiguration, recovery from stalled robots and transition batches (issue 22)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import astrobot_mnf as am
from astrobot_mnf import seeds
from astrobot_mnf.cli.main import main
from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.collision.pairs import robots_in_collision
from astrobot_mnf.coordination import RunConfig, plan_field, plan_transition
from astrobot_mnf.coordination import direct_repair as dr
from astrobot_mnf.coordination import direct_timing as dt
from astrobot_mnf.coordination import reconfigure as rc
from astrobot_mnf.coordination.recovery import configuration_at, plan_recovery, stall_robots
from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_read import load_batch
from astrobot_mnf.targets import assign_targets, random_targets


def run(*args, capsys):
    """The command line in this process: (exit code, stdout, stderr)."""
    code = main([str(a) for a in args])
    got = capsys.readouterr()
    return code, got.out, got.err


@pytest.fixture(scope="module")
def demo():
    layout = am.load_layout("demo-19")
    return layout, CollisionModel(layout)


def _pair(model, s):
    return [assign_targets(model, random_targets(model, seeds.field_seed(s, k))) for k in (0, 1)]


@pytest.fixture(scope="module")
def direct(demo):
    _, model = demo
    a, b = _pair(model, 1)
    cfg = RunConfig(seed=1)
    return a, b, rc.plan_direct(model, a.angles, b, cfg), plan_transition(model, a, b, cfg)


def test_direct_plan_is_verified_complete_and_faster_than_via_fold(demo, direct):
    _, model = demo
    a, b, res, via = direct
    assert res.completeness == 1.0 and res.collisions == 0 and res.verification["ok"]
    np.testing.assert_array_equal(res.paths[0], a.angles)
    np.testing.assert_array_equal(res.paths[-1][b.has_target], b.angles[b.has_target])
    assert verify(model, res.paths).n_collisions == 0  # checked again, independently
    assert res.strategy["route"] == "direct" and res.strategy["round"] in rc.ROUNDS
    timing = res.strategy["timing"]
    assert timing["steps_after"] <= timing["steps_before"]
    assert via.completeness == 1.0
    assert res.motion_time_s < 0.8 * via.motion_time_s


def test_waypoints_fold_beta_in_line_and_are_free(demo):
    _, model = demo
    a, b = _pair(model, 2)
    w = rc.waypoints(model, a.angles, b, np.zeros(model.n_robots, bool))
    fold = model.arrays.parked
    np.testing.assert_array_equal(w[:, 1], fold[:, 1])
    assert not robots_in_collision(model, w).any()
    lim = model.arrays.alpha_limits
    assert np.all((w[:, 0] >= lim[:, 0]) & (w[:, 0] <= lim[:, 1]))
    # in line: alpha turns back by at least what beta folds (unless clipped at the limit)
    back = a.angles[:, 0] - w[:, 0]
    assert np.all((back >= fold[:, 1] - a.angles[:, 1] - 1e-12) | (w[:, 0] == lim[:, 0]))
    every = rc.waypoints(model, a.angles, b, np.ones(model.n_robots, bool))
    np.testing.assert_array_equal(every, fold)


def test_budget_moves_only_the_slow_robots_toward_their_fastest_waypoint():
    deg = np.radians
    # robot 0: (59, 13) -> (358, 145) deg through alpha 0 travels 167 + 358 deg, at
    # best 299 deg (alpha >= 226); robot 1 is fast already and keeps its alpha
    start = deg(np.array([[59.0, 13.0], [100.0, 150.0]]))
    goal = deg(np.array([[358.0, 145.0], [110.0, 160.0]]))
    beta = deg(np.array([180.0, 180.0]))
    limits = deg(np.array([[0.0, 360.0], [0.0, 360.0]]))
    alpha = deg(np.array([0.0, 70.0]))
    out = rc.within_budget(alpha, start, goal, beta, limits, slack=0.0)
    travel = rc._own_time(out, start, goal, beta)
    assert travel[0] == pytest.approx(deg(299.0))
    assert out[1] == alpha[1] and travel[1] <= travel[0]
    assert np.all((out >= limits[:, 0]) & (out <= limits[:, 1]))
    # a generous budget keeps every alpha
    kept = rc.within_budget(alpha, start, goal, beta, limits, slack=1.0)
    np.testing.assert_array_equal(kept, alpha)


def _legs(model, fold_all=False):
    """Leg 1 and leg 2 of one round of demo pair 3 (every robot folded with
    ``fold_all``): ``(config, leg1, leg2, waypoints)``."""
    a, b = _pair(model, 3)
    cfg, rng = RunConfig(), seeds.field_stream(3, seeds.PLANNER)
    none = np.zeros(model.n_robots, bool)
    fold = ~none if fold_all else none
    return (cfg, *rc._one_round(model, a.angles, b, cfg, fold, none, rng))


def test_overlap_without_offset_is_the_two_legs_in_turn(demo):
    _, model = demo
    cfg, leg1, leg2, _ = _legs(model)
    seq = dt.overlapped(leg1, leg2, leg1.steps)
    np.testing.assert_array_equal(seq, np.concatenate([leg1.paths, leg2.paths[1:]]))
    tau = dt.earliest_overlap(leg1, leg2)
    assert 0 <= tau <= leg1.steps
    early = dt.overlapped(leg1, leg2, tau)
    assert len(early) <= len(seq)
    np.testing.assert_array_equal(early[-1], seq[-1])
    # every robot is on its waypoint when leg 2 moves it: no step jumps
    assert np.abs(np.diff(early, axis=0)).max() <= cfg.max_step_rad + 1e-12


def test_retimed_legs_end_where_they_did_and_never_take_longer(demo):
    _, model = demo
    cfg, leg1, leg2, _ = _legs(model)
    arrive, need = dt.arrivals_and_needs(leg1, leg2)
    assert (arrive + need).max() - leg2.steps == dt.earliest_overlap(leg1, leg2)
    new1, new2, info = dt.retime_legs(model, leg1, leg2, cfg.max_step_rad)
    assert info["steps_before"] == (arrive + need).max()
    assert info["steps_after"] <= info["steps_before"] and info["turns"] >= 1
    for old, new in ((leg1, new1), (leg2, new2)):
        np.testing.assert_array_equal(new.paths[0], old.paths[0])
        np.testing.assert_array_equal(new.paths[-1], old.paths[-1])
        assert np.abs(np.diff(new.paths, axis=0)).max() <= cfg.max_step_rad * (1 + 1e-9)
        assert verify(model, new.paths).n_collisions == 0
    tau, path, report = dt.overlap(model, new1, new2, True)
    assert report["n_collisions"] == 0 and len(path) - 1 <= leg1.steps + leg2.steps
    np.testing.assert_array_equal(path[-1], leg2.paths[-1])


def test_bridges_take_folded_robots_past_their_fold(demo):
    """Every robot through the fold (the fold-all round): the latest robots bridged past
    their waypoints end the plan sooner, verified, from the same start to the same end."""
    _, model = demo
    cfg, leg1, leg2, w = _legs(model, fold_all=True)
    np.testing.assert_array_equal(w, model.arrays.parked)
    tau, path, report = dt.overlap(model, leg1, leg2, True)
    out = dt.bridge(model, leg1, leg2, tau, cfg.max_step_rad)
    assert out is not None
    tau2, bridged, report2 = out
    assert tau2 < tau and len(bridged) < len(path) and report2["n_collisions"] == 0
    assert verify(model, bridged).n_collisions == 0  # checked again, independently
    np.testing.assert_array_equal(bridged[0], path[0])
    np.testing.assert_array_equal(bridged[-1], path[-1])
    assert np.abs(np.diff(bridged, axis=0)).max() <= cfg.max_step_rad * (1 + 1e-9)
    # a bridged robot skips its waypoint: it is never folded on the way
    skipped = ~np.any(np.all(bridged == w, axis=2), axis=0) & np.any(path != path[0], axis=(0, 2))
    assert skipped.any()


def test_direct_refuses_a_colliding_start(demo):
    _, model = demo
    a, b = _pair(model, 1)
    q = model.arrays.parked.copy()
    q[0] = q[1] = (0.0, 0.0)  # neighbours 0 and 1 stretched at each other
    q[1] = (np.pi, 0.0)
    if not robots_in_collision(model, q).any():
        pytest.skip("this pose does not collide on demo-19")
    with pytest.raises(InputError, match="start"):
        rc.plan_direct(model, q, b, RunConfig())


def test_direct_refuses_a_start_outside_the_joint_limits(demo):
    _, model = demo
    _, b = _pair(model, 1)
    q = model.arrays.parked.copy()
    q[3, 1] = model.arrays.beta_limits[3, 1] + 0.1  # beta past its upper limit
    robot = int(model.arrays.ids[3])
    with pytest.raises(InputError, match=f"robot {robot} is outside its joint limits"):
        rc.plan_direct(model, q, b, RunConfig())


def test_api_plan_with_start(demo):
    layout, model = demo
    ta, tb = (random_targets(model, seeds.field_seed(1, k)) for k in (0, 1))
    res = am.plan(layout, tb, RunConfig(seed=1), start=ta)
    assert res.strategy["route"] == "direct" and res.collisions == 0
    with pytest.raises(InputError, match="not both"):
        am.plan(layout, tb, start=ta, start_targets=ta)


@pytest.fixture(scope="module")
def executed(demo):
    layout, _ = demo
    return am.plan(layout, am.random_targets(layout, 5), RunConfig(seed=5))


def test_configuration_at_interpolates_and_refuses_bad_times(executed):
    p = executed
    np.testing.assert_array_equal(configuration_at(p, 0.0), p.paths[0])
    np.testing.assert_array_equal(configuration_at(p, None), p.paths[-1])
    np.testing.assert_allclose(configuration_at(p, 2.5 * p.dt), 0.5 * (p.paths[2] + p.paths[3]))
    for bad in (-1.0, p.motion_time_s + 1.0, float("nan")):
        with pytest.raises(InputError, match="at-time"):
            configuration_at(p, bad)


def test_recovery_never_touches_the_stalled_robot(demo, executed):
    layout, model = demo
    p = executed
    t = 0.5 * p.motion_time_s
    moving = np.flatnonzero(np.any(p.paths[0] != p.paths[-1], axis=1))
    k = int(moving[len(moving) // 2])
    rid = int(layout.arrays.ids[k])
    res = plan_recovery(p, [rid], at_time=t)
    q = configuration_at(p, t)
    assert res.collisions == 0 and res.strategy["stalled"] == [rid]
    assert not res.has_target[k]
    assert {"robot": rid, "reason": "offline_robot", "detail": ""} in res.rejected
    np.testing.assert_allclose(res.paths[:, k], np.broadcast_to(q[k], res.paths[:, k].shape))
    # checked on the original layout, the stalled robot an ordinary robot standing still
    assert verify(model, res.paths).n_collisions == 0
    np.testing.assert_allclose(res.paths[0], q, atol=1e-12)
    assert res.layout.arrays.offline[k] and int(res.reached.sum()) >= 1


def test_stalled_robots_are_offline_layout_robots(demo, executed):
    layout, _ = demo
    q = configuration_at(executed, None)
    rid = int(layout.arrays.ids[3])
    stalled = stall_robots(layout, q, [rid])
    assert stalled.arrays.offline.tolist() == [i == 3 for i in range(layout.n_robots)]
    np.testing.assert_allclose(stalled.arrays.parked[3], q[3])
    with pytest.raises(InputError, match="no robot 9999"):
        stall_robots(layout, q, [9999])


def test_recovery_from_the_end_with_no_stall_changes_nothing(executed):
    res = am.recover(executed, [])
    assert res.completeness == 1.0 and res.steps <= 1 and res.collisions == 0


@pytest.fixture(scope="module")
def result_file(tmp_path_factory, executed):
    path = tmp_path_factory.mktemp("rec") / "r.h5"
    am.save(executed, path)
    return path


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--direct"], "--direct: needs --from-targets"),
        (["--at-time", "1"], "--at-time: needs --start-from"),
        (["--stalled", "3"], "--stalled: needs --start-from"),
        (["--start-from", "{r}", "--at-time", "-1"], "--at-time"),
        (["--start-from", "{r}", "--at-time", "9999"], "at-time: must lie within"),
        (["--start-from", "{r}", "--stalled", "9999"], "no robot 9999"),
        (["--start-from", "{r}", "--stalled", "3,x"], "--stalled: expected robot ids"),
        (["--start-from", "{csv}"], "cannot open as HDF5"),
    ],
)
def test_cli_bad_input_exit_2(args, needle, result_file, tmp_path, capsys):
    csv = tmp_path / "t.csv"
    csv.write_text("robot,x,y\n")
    args = [a.format(r=result_file, csv=csv) for a in args]
    code, _, err = run("run", "demo-19", "-q", *args, capsys=capsys)
    assert code == 2, err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_cli_direct_and_recovery(tmp_path, result_file, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    for seed, f in ((1, a), (2, b)):
        assert run("targets", "random", "demo-19", "--seed", seed, "-o", f, capsys=capsys)[0] == 0
    code, out, err = run(
        "demo-19", "--from-targets", a, "--targets", b, "--direct", "--json", capsys=capsys
    )
    assert code == 0, err
    s = json.loads(out)["strategy"]
    assert s["route"] == "direct" and s["via_fold"]["collisions"] == 0
    assert s["lower_bound_s"] > 0
    out = tmp_path / "rec.h5"
    code, text, err = run(
        "run", "--start-from", result_file, "--at-time", "2", "--stalled", "3", "--out", out,
        capsys=capsys,
    )  # fmt: skip
    assert code == 0, err
    assert "stalled     3 at t = 2.00 s" in text
    back = am.load_result(out)
    assert back.layout.arrays.offline[back.layout.index_of(3)] and back.collisions == 0


def test_transition_job_row(demo):
    from astrobot_mnf.batch.jobs import FieldJob
    from astrobot_mnf.batch.transition_job import TRANSITION_COLUMNS, solve_transition

    layout, model = demo

    class Spec:
        keep_paths = False

    rec = solve_transition(model, Spec(), FieldJob(0, 0, 0, 7, {}, None), RunConfig())
    s = rec.summary
    assert {n for n, _ in TRANSITION_COLUMNS} <= set(s)
    assert s["collisions"] == 0 and s["via_collisions"] == 0 and s["completeness"] == 1.0
    assert s["time_ratio"] == pytest.approx(s["motion_time_s"] / s["via_motion_time_s"])
    assert 0 < s["lower_bound_s"] <= s["motion_time_s"]
    assert s["via_start_completeness"] == 1.0


@pytest.mark.slow
def test_batch_transitions_rows_and_report(tmp_path, capsys):
    out, rep = tmp_path / "t.h5", tmp_path / "rep"
    code, _, err = run("batch", "demo-19", "--transitions", "--fields", "2", "--out", out,
                       "--workers", "1", "--quiet", capsys=capsys)  # fmt: skip
    assert code == 0, err
    batch = load_batch(out)
    s = batch.summary
    assert batch.attrs["kind"] == "transition" and len(s["completeness"]) == 2
    assert np.all(s["via_motion_time_s"] > 0) and np.all(s["collisions"] == 0)
    np.testing.assert_allclose(s["time_ratio"], s["motion_time_s"] / s["via_motion_time_s"])
    code, _, err = run("report", out, "--out", rep, capsys=capsys)
    assert code == 0, err
    assert "## Transitions: direct vs A -> fold -> B" in (rep / "report.md").read_text()
    report = json.loads((rep / "report.json").read_text())
    facts = report["transitions"]
    assert facts["pairs"] == 2 and facts["direct_collisions"] == 0
    assert "transitions.png" in report["figures"] and (rep / "transitions.png").stat().st_size
    assert "transitions.png" in (rep / "report.md").read_text()
    assert run("targets", "random", "demo-19", "-o", tmp_path / "t.csv", capsys=capsys)[0] == 0
    code, _, err = run("batch", "demo-19", "--transitions", "--targets-dir", tmp_path, "--out",
                       tmp_path / "x.h5", capsys=capsys)  # fmt: skip
    assert code == 2 and "--transitions" in err


def test_plan_field_rest_defaults_to_the_fold(demo):
    _, model = demo
    a, _ = _pair(model, 4)
    cfg = RunConfig(seed=4)
    one = plan_field(model, a, cfg, verify_result=False)
    two = plan_field(model, a, cfg, verify_result=False, rest=model.arrays.parked)
    np.testing.assert_array_equal(one.paths, two.paths)


def test_transition_figure_draws_incomplete_pairs_apart():
    from astrobot_mnf.viz.report_transition import transition_figure

    summary = {
        "motion_time_s": np.array([15.0, 20.0, 18.0]),
        "via_motion_time_s": np.array([26.0, 27.0, 25.0]),
        "lower_bound_s": np.array([11.5, 11.7, 11.2]),
        "completeness": np.array([1.0, 0.99, 1.0]),
    }
    fig = transition_figure(summary)
    left = fig.axes[0]
    sizes = [len(c.get_offsets()) for c in left.collections]
    assert sizes == [2, 1]  # complete pairs, incomplete pairs
    assert left.get_xlim()[1] > 27.0


def test_rounds_plan_leg2_without_the_residual_stage(demo, monkeypatch):
    _, model = demo
    seen = []
    plan = rc.plan_field

    def spy(model, goal, config, **kw):
        seen.append(config.local_samples)
        return plan(model, goal, config, **kw)

    monkeypatch.setattr(rc, "plan_field", spy)
    a, b = _pair(model, 1)
    res = rc.plan_direct(model, a.angles, b, RunConfig(seed=1))
    assert res.completeness == 1.0 and seen and set(seen) == {0}
    tried = res.strategy["tried"]
    assert [t["round"] for t in tried[:2]] == ["fast", "in-line"]
    kept = [t["motion_time_s"] for t in tried if t["motion_time_s"] is not None]
    assert res.motion_time_s == min(kept)


def test_shortest_fold_turns_alpha_a_full_turn_only_where_shorter(demo):
    deg = np.radians
    parked = deg(np.array([[0.0, 180.0], [0.0, 180.0], [0.0, 180.0]]))
    # robot 0: 300 -> 330 deg travels 630 deg through alpha 0, 90 through 360; robot 1:
    # 20 -> 40 deg is shorter through 0; robot 2 would be shorter turned, but its
    # alpha range ends at 300 deg
    start = deg(np.array([[300.0, 170.0], [20.0, 170.0], [300.0, 170.0]]))
    goal = deg(np.array([[330.0, 150.0], [40.0, 150.0], [290.0, 150.0]]))
    hi = deg(np.array([360.0, 360.0, 300.0]))
    out = rc._shortest_fold(parked, start, goal, hi)
    np.testing.assert_allclose(np.degrees(out[:, 0]), [360.0, 0.0, 0.0])
    np.testing.assert_array_equal(out[:, 1], parked[:, 1])
    # the turned fold is the same pose: as free as the fold in waypoints()
    _, model = demo
    a, b = _pair(model, 2)
    every = np.ones(model.n_robots, bool)
    w = rc.waypoints(model, a.angles, b, every, turn_fold=True)
    assert not robots_in_collision(model, w).any()
    turned = w[:, 0] != model.arrays.parked[:, 0]
    assert turned.any()
    np.testing.assert_allclose(w[turned, 0], model.arrays.parked[turned, 0] + 2 * np.pi)


def test_near_adds_the_robots_within_reach(demo):
    _, model = demo
    one = np.zeros(model.n_robots, bool)
    one[0] = True
    near = dr.near(model, one)
    rr = model.rr_pairs
    expect = set(rr[rr[:, 0] == 0, 1]) | set(rr[rr[:, 1] == 0, 0]) | {0}
    assert set(np.flatnonzero(near)) == expect and len(expect) > 1
    assert not dr.near(model, np.zeros(model.n_robots, bool)).any()
