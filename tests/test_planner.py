"""The planner interface: three planners, one Problem in, one FieldOutcome out."""

from __future__ import annotations

import numpy as np
import pytest

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.coordination import Failure, FieldOutcome, RunConfig
from astrobot_mnf.coordination.gradient import Algorithm1, CoordinatorConfig, coordinate
from astrobot_mnf.coordination.guarded import GuardedDescent, descend
from astrobot_mnf.coordination.planner import Planner, Problem
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import preset_layout
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.flow import FlowConfig, GradientFlow, gradient_flow
from astrobot_mnf.potentials import MNF, Association, MNFParams
from astrobot_mnf.targets import assign_targets, random_targets
from tests.goldens import recorded


def _point_problem():
    setup = sc.TABLE1[0]
    scene, q0 = sc.make_scenario(setup, 1000)
    params = MNFParams(lambda1=0.4, lambda2=setup.lambda2, lambda3=setup.lambda3, beta=10.0)
    return scene, q0, MNF(params, Association.total(setup.agents))


def test_problem_validates_at_the_boundary():
    with pytest.raises(InputError, match=r"start: expected an array of shape \(N, 2\)"):
        Problem(np.zeros(3), np.zeros(3))
    with pytest.raises(InputError, match=r"goal: expected an array of shape \(3, 2\)"):
        Problem(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(InputError, match="start: non-finite value for agent index 1"):
        Problem([[0, 0], [np.nan, 0]], np.zeros((2, 2)))
    with pytest.raises(InputError, match="active: expected a boolean array"):
        Problem(np.zeros((2, 2)), np.zeros((2, 2)), active=[1, 0])
    p = Problem(np.zeros((2, 2)), np.ones((2, 2)))
    assert p.active.tolist() == [True, True] and not p.start.flags.writeable


def test_guarded_descent_is_descend_through_the_interface():
    model = CollisionModel(preset_layout("demo-19"))
    a = assign_targets(model, random_targets(model, 3))
    fold = model.arrays.parked
    planner = GuardedDescent(model, RunConfig(), np.random.default_rng(0))
    assert isinstance(planner, Planner)
    got = planner.solve(Problem(fold, a.angles, a.has_target))
    want = descend(model, fold, a.angles, a.has_target, RunConfig(), np.random.default_rng(0))
    assert isinstance(got, FieldOutcome)
    np.testing.assert_array_equal(got.paths, want.paths)
    # one forward descent, no retries or re-planning: 17 of 19 (measured; bit-exact)
    assert got.reached.sum() == 17 and a.has_target.sum() == 19
    assert set(got.failure[got.failed]) == {Failure.DEADLOCK}
    with pytest.raises(InputError, match="the problem has 3 agents, the planner's space has 19"):
        planner.solve(Problem(np.zeros((3, 2)), np.zeros((3, 2))))


def test_algorithm1_and_flow_through_the_interface():
    scene, q0, mnf = _point_problem()
    cfg = CoordinatorConfig(max_step=0.05, max_steps=1500, tolerance=0.05, deadlock_window=300)
    alg = Algorithm1(scene, mnf, cfg)
    got = alg.solve(Problem(q0, scene.targets))
    want = coordinate(scene, mnf, cfg, q0)
    np.testing.assert_array_equal(got.paths, want.paths)
    gold = recorded()["paper-t1c0-s1000"]["mnf"]  # the same run, recorded
    assert (got.steps, int(got.reached.sum()), got.collisions) == (
        gold["steps"], gold["reached"], gold["collisions"],
    )  # fmt: skip
    with pytest.raises(InputError, match="goal: a point scene's targets are fixed"):
        alg.solve(Problem(q0, np.asarray(scene.targets) + 1.0))
    with pytest.raises(InputError, match="active: Algorithm 1 moves every agent"):
        alg.solve(Problem(q0, scene.targets, active=np.arange(len(q0)) > 0))
    fcfg = FlowConfig(max_steps=400)
    flow = GradientFlow(scene, mnf, fcfg).solve(Problem(q0, scene.targets))
    again = gradient_flow(scene, mnf, fcfg, q0)
    np.testing.assert_array_equal(flow.paths, again.paths)
    # flow times: the clock is increasing and arrival times are clock readings
    assert flow.clock.shape == (flow.steps + 1,) and np.all(np.diff(flow.clock) > 0)
    t = flow.convergence_time()
    r = flow.reached
    np.testing.assert_array_equal(t[r], flow.clock[flow.convergence_step[r]])
    assert flow.motion_time_s == flow.clock[-1]
    assert set(flow.failure[~r]) <= {Failure.DEADLOCK, Failure.STEP_LIMIT}


def test_flow_step_limit_and_deadlock_are_failures():
    scene, q0, mnf = _point_problem()
    short = GradientFlow(scene, mnf, FlowConfig(max_steps=5)).solve(Problem(q0, scene.targets))
    assert short.steps == 5 and not short.reached.all()
    assert set(short.failure[~short.reached]) == {Failure.STEP_LIMIT}
