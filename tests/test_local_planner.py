"""The residual-cluster stage: boxed-in targets proven unreachable, knots solved locally."""

from __future__ import annotations

import numpy as np
import pytest

from astrobot_mnf import kinematics as kin
from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.collision.cluster import ClusterSpace
from astrobot_mnf.collision.reachability import boxed_in
from astrobot_mnf.coordination import RunConfig, plan_field, run_random_field
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import Layout, Obstacle, preset_layout
from astrobot_mnf.layout.hexgrid import GEOMETRIES
from astrobot_mnf.targets import Assignment

ROBOT = GEOMETRIES["sdss-v"].to_robot(0, 0.0, 0.0, orientation=0.0)
#: alpha at 1 deg, just above its lower limit (0): the arm can only turn one way
TARGET = np.radians([1.0, 20.0])
#: the descent deadlocks on this knot of three robots when escapes and retries are off
KNOT = RunConfig(max_escapes=0, retries=0, deadlock_window=5)


def _boxed_model(ahead_deg: float = 8.0) -> CollisionModel:
    """One robot and one fiducial where its fiber would be ``ahead_deg`` further on in
    both joints: the only way out of the target (alpha up, beta up) runs into it."""
    lay = Layout(robots=(ROBOT,), name="boxed")
    tip = kin.fiber(lay.arrays, (TARGET + np.radians(ahead_deg))[None])[0]
    fid = Obstacle.disc(1, float(tip[0]), float(tip[1]), 1.0)
    return CollisionModel(Layout(robots=(ROBOT,), obstacles=(fid,), name="boxed"))


def _assignment(model: CollisionModel, target: np.ndarray) -> Assignment:
    return Assignment(
        angles=target[None].copy(), has_target=np.array([True]), problems=(), n_given=1
    )


def test_boxed_in_target_is_proven_unreachable():
    model = _boxed_model()
    space = ClusterSpace(model, model.arrays.parked, np.array([0]))
    assert space.clearances(TARGET[None, None]).min() > 0  # the target itself is free
    cert = boxed_in(model, 0, TARGET)
    assert cert is not None
    assert cert.obstacles == ("fiducial 1",)
    assert cert.resolution_deg == 1.0 and cert.alpha_deg == (0.0, 360.0)
    assert 0 < cert.pocket < cert.cells and cert.blocked > 0
    res = plan_field(model, _assignment(model, TARGET), RunConfig(retries=0))
    s = res.summary()
    assert res.failure[0] == "unreachable" and not res.reached[0]
    assert s["n_unreachable"] == 1 and s["n_deadlock"] == 0 and s["collisions"] == 0
    assert s["failures"]["0"]["certificate"]["kind"] == "boxed-in"
    assert res.strategy["local"]["unreachable"] == [0]
    assert res.strategy["local"]["still_failing"] == []


def test_boxed_in_proves_nothing_about_a_reachable_target():
    model = _boxed_model()
    other_side = np.radians([180.0, 20.0])
    for res_deg in (0.5, 1.0, 5.0, 30.0):
        assert boxed_in(model, 0, other_side, res_deg) is None
    # coarse cells are blocked less often: a coarse lattice may fail to prove it
    assert boxed_in(model, 0, TARGET, 30.0) is None
    free = CollisionModel(Layout(robots=(ROBOT,), name="free"))
    assert boxed_in(free, 0, TARGET) is None


def test_blocked_cells_collide_everywhere():
    """Soundness of the certificate's cells: dense samples around the pocket's way out
    (alpha and beta beyond the fiducial) all collide where the lattice says blocked."""
    model = _boxed_model()
    space = ClusterSpace(model, model.arrays.parked, np.array([0]), static=True)
    q = TARGET + np.radians(8.0)  # the fiber on the fiducial's centre
    rng = np.random.default_rng(0)
    qs = q + rng.uniform(-np.radians(0.5), np.radians(0.5), (200, 2))
    assert (space.clearances(qs[:, None]) < 0).all()


def test_three_robot_knot_is_solved_locally():
    model = CollisionModel(preset_layout("demo-19"))
    res = run_random_field(model, 3, KNOT)
    local = res.strategy["local"]
    assert local["clusters"][0]["component"] == [2, 3, 10]  # what the descent left
    assert sorted(local["solved"]) == [2, 3, 10]
    assert local["samples"] > 0  # the straight joint move was not enough: RRT-Connect ran
    assert local["clusters"][0]["levels"][0]["robots"] == 3
    assert res.reached.all() and res.collisions == 0
    assert np.array_equal(res.paths[-1], res.target_angles)  # exactly on target
    assert np.abs(np.diff(res.paths, axis=0)).max() <= KNOT.max_step_rad + 1e-12
    assert verify(model, res.paths).ok
    s = res.summary()
    assert s["local_solved"] == 3 and s["local_wall_s"] > 0 and s["n_failed"] == 0


@pytest.mark.slow
def test_knot_without_the_stage_deadlocks_and_the_stage_is_deterministic():
    model = CollisionModel(preset_layout("demo-19"))
    before = run_random_field(model, 3, KNOT.with_values({"local_samples": 0}))
    assert sorted(before.robot_ids[before.failed]) == [2, 3, 10]
    assert set(before.failure[before.failed]) == {"deadlock"}
    assert "local" not in before.strategy
    a, b = run_random_field(model, 3, KNOT), run_random_field(model, 3, KNOT)
    assert np.array_equal(a.paths, b.paths)


def test_a_cluster_beyond_the_effort_bound_stays_failing():
    """60 steps: no robot folds, one component of 18 robots, more than local_max_robots."""
    model = CollisionModel(preset_layout("demo-19"))
    res = run_random_field(model, 0, RunConfig(max_steps=60))
    local = res.strategy["local"]
    (cluster,) = local["clusters"]
    assert cluster["too_large"] and not cluster["solved"] and local["samples"] == 0
    assert len(local["still_failing"]) == res.summary()["n_failed"] == 18
    assert set(res.failure[res.failed]) == {"deadlock"} and res.collisions == 0


def test_fields_without_failures_skip_the_stage():
    model = CollisionModel(preset_layout("demo-19"))
    res = run_random_field(model, 0, RunConfig())
    assert res.reached[res.has_target].all() and "local" not in res.strategy
    s = res.summary()
    assert s["local_solved"] == 0 and s["local_wall_s"] == 0.0 and s["n_unreachable"] == 0


@pytest.mark.parametrize(
    "bad",
    [
        {"local_samples": -1},
        {"local_samples": 1.5},
        {"local_resolution_deg": 0.0},
        {"local_resolution_deg": 0.01},
        {"local_resolution_deg": 45.0},
        {"local_max_robots": 0},
    ],
)
def test_bad_local_settings_are_refused(bad):
    name = next(iter(bad))
    with pytest.raises(InputError, match=name):
        RunConfig(**bad)


def test_targets_check_lists_a_boxed_in_target(tmp_path, capsys):
    from astrobot_mnf.cli.main import main
    from astrobot_mnf.layout.io import save_layout
    from astrobot_mnf.targets import Targets, save_targets

    model = _boxed_model()
    save_layout(model.layout, tmp_path / "boxed.json")
    tip = kin.fiber(model.arrays, TARGET[None])
    targets = Targets(robot_ids=np.array([0]), xy=tip, angles=TARGET[None].copy())
    save_targets(targets, tmp_path / "t.json")
    assert main(["targets", "check", str(tmp_path / "boxed.json"), str(tmp_path / "t.json")]) == 0
    out = capsys.readouterr().out
    assert "1 usable targets are unreachable" in out and "boxed in by fiducial 1" in out


def test_assign_avoids_a_boxed_in_candidate():
    from astrobot_mnf.assignment.catalog import Catalog
    from astrobot_mnf.assignment.problem import BLOCK_BOXED, build_problem

    model = _boxed_model()
    boxed = kin.fiber(model.arrays, TARGET[None])[0]
    free = kin.fiber(model.arrays, np.radians([[180.0, 20.0]]))[0]
    cat = Catalog.from_arrays(["boxed", "free"], np.stack([boxed, free]))
    problem = build_problem(model, cat)
    by_target = {int(t): str(b) for t, b in zip(problem.cands.target, problem.block, strict=True)}
    assert by_target == {0: BLOCK_BOXED, 1: ""}


def test_report_table_of_the_local_stage():
    from astrobot_mnf.viz.report import local_planner

    s = {
        "n_failed": np.array([0, 3, 2]),
        "n_unreachable": np.array([0, 1, 2]),
        "local_solved": np.array([0, 2, 0]),
        "local_wall_s": np.array([0.0, 0.3, 0.1]),
    }
    rows = dict(local_planner(s))
    assert rows == {
        "solved locally": 2,
        "proven unreachable": 3,
        "still failing": 2,
        "fields that ran the local stage": 2,
    }
    assert local_planner({"n_failed": np.array([1])}) == []  # a file from before
