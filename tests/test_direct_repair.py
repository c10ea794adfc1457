"""The direct plan's stalled robots rescued in leg 1, and starts proven trapped (issue 22)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import astrobot_mnf as am
from astrobot_mnf import seeds
from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.coordination import RunConfig
from astrobot_mnf.coordination import direct_repair as dr
from astrobot_mnf.coordination import reconfigure as rc
from astrobot_mnf.coordination.field import descend_with_retries
from astrobot_mnf.coordination.guarded import last_move_step
from astrobot_mnf.coordination.outcome import Failure
from astrobot_mnf.targets import Assignment, assign_targets, random_targets
from tests.test_local_planner import TARGET, _boxed_model


@pytest.fixture(scope="module")
def leg1():
    """Leg 1 of a demo-19 pair (every robot on its waypoint) and its waypoints."""
    layout = am.load_layout("demo-19")
    model = CollisionModel(layout)
    a, b = (assign_targets(model, random_targets(model, seeds.field_seed(3, k))) for k in (0, 1))
    none = np.zeros(model.n_robots, bool)
    w = rc.waypoints(model, a.angles, b, none, none, rc.FAST_SLACK)
    out, _ = descend_with_retries(
        model, a.angles, w, model.online.copy(), RunConfig(), seeds.generator(3)
    )
    assert out.reached.all()
    return model, out, w


def _stall(model, leg, robot: int, at: int):
    """``leg`` with ``robot`` frozen from step ``at`` on, as a deadlocked descent leaves it."""
    paths = leg.paths.copy()
    paths[at:, robot] = paths[at, robot]
    reached = leg.reached.copy()
    reached[robot] = False
    failure = np.where(reached, "", Failure.DEADLOCK.value)
    return dataclasses.replace(leg, paths=paths, reached=reached, failure=failure,
                               convergence_step=last_move_step(paths, reached))  # fmt: skip


def test_rescue_splices_the_stalled_robot_in_once_its_neighbours_are_home(leg1):
    model, leg, w = leg1
    moving = np.flatnonzero(leg.start_step >= 0)
    k = int(moving[np.argmax(np.abs(leg.paths[-1] - leg.paths[0]).max(axis=1)[moving])])
    at = max(1, int(last_move_step(leg.paths, np.ones(model.n_robots, bool))[k]) // 3)
    stalled = _stall(model, leg, k, at)
    out = dr.rescue_leg1(model, stalled, w, RunConfig(seed=3))
    assert out.reached.all() and not out.failed.size
    np.testing.assert_array_equal(out.paths[-1], w)
    assert verify(model, out.paths).n_collisions == 0
    # it waits where it stalled until every robot within two reaches has arrived ...
    one = np.zeros(model.n_robots, bool)
    one[k] = True
    ring = dr.near(model, dr.near(model, one)) & ~one
    arrive = last_move_step(stalled.paths, np.ones(model.n_robots, bool))
    t_s = int(arrive[ring].max())
    assert t_s < stalled.steps
    np.testing.assert_array_equal(out.paths[: t_s + 1, k], stalled.paths[: t_s + 1, k])
    assert np.any(out.paths[t_s + 1, k] != stalled.paths[at, k])
    # ... and the robots it did not move keep their own motion
    moved = np.any(out.paths[t_s:] != out.paths[t_s], axis=(0, 2))
    keep = ~moved
    n = min(len(out.paths), len(stalled.paths))
    np.testing.assert_array_equal(out.paths[:n, keep], stalled.paths[:n, keep])


def test_rescue_that_solves_nothing_returns_the_leg():
    model = _boxed_model()  # its start is boxed in: no search can reach the fold
    fold = model.arrays.parked.copy()
    leg, _ = descend_with_retries(model, TARGET[None], fold, np.array([True]),
                                  RunConfig(retries=0), seeds.generator(0))  # fmt: skip
    assert leg.failed.tolist() == [0]
    assert dr.rescue_leg1(model, leg, fold, RunConfig(local_samples=200)) is leg


def _goal(angles) -> Assignment:
    return Assignment(angles=np.asarray(angles, float)[None], has_target=np.array([True]),
                      problems=(), n_given=1)  # fmt: skip


def test_a_start_boxed_in_away_from_the_goal_is_proven_unreachable():
    model = _boxed_model()
    other_side = np.radians([180.0, 20.0])
    certs = dr.boxed_in_starts(model, TARGET[None], _goal(other_side), [0])
    assert list(certs) == ["0"] and certs["0"]["kind"] == "boxed-in"
    assert certs["0"]["goal_pocket"] is False and certs["0"]["obstacles"] == ["fiducial 1"]
    res = rc.plan_direct(model, TARGET[None], _goal(other_side), RunConfig(local_samples=50))
    assert not res.reached[0] and res.failure[0] == Failure.UNREACHABLE.value
    assert res.strategy["start_boxed_in"] == certs and res.collisions == 0
    summary = res.summary()
    assert summary["n_unreachable"] == 1
    assert summary["failures"]["0"]["certificate"] == certs["0"]


def test_no_certificate_where_the_goal_shares_the_pocket_or_the_start_is_free():
    model = _boxed_model()
    near_goal = TARGET + np.radians([0.5, 0.5])
    assert dr.boxed_in_starts(model, TARGET[None], _goal(near_goal), [0]) == {}
    free = np.radians([180.0, 20.0])
    assert dr.boxed_in_starts(model, free[None], _goal(TARGET), [0]) == {}
    assert dr.boxed_in_starts(model, TARGET[None], _goal(free), []) == {}
