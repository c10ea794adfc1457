"""A fast stand-in field solver for the batch tests (no tests in this module).

It has the ``run_random_field``/``plan_field`` signatures of ``astrobot_mnf.coordination``
and returns real FieldOutcome objects built from a seeded generator, so store, engine
and resume tests run in milliseconds per field. ``FAKE_SOLVER_SLEEP`` (seconds) slows
each field down so a test can kill a run halfway.
"""

from __future__ import annotations

import os
import time

import numpy as np

from astrobot_mnf.coordination.outcome import FieldOutcome

SOLVER = "tests.test_batch_support"


def fake_result(n_robots: int, seed: int, max_steps: int = 100, keep=True):
    """A FieldOutcome with deterministic, random contents."""
    rng = np.random.default_rng(seed)
    has = rng.random(n_robots) < 0.9
    reached = has & (rng.random(n_robots) < min(1.0, max_steps / 120))
    steps = int(rng.integers(20, 40))
    failure = np.where(has & ~reached, rng.choice(["deadlock", "displaced"], n_robots), "")
    blocking = np.where((has & ~reached)[:, None], rng.integers(0, n_robots, (n_robots, 2)), -1)
    conv = np.where(reached, rng.integers(1, steps, n_robots), -1)
    return FieldOutcome(
        robot_ids=np.arange(n_robots) + 100,
        has_target=has,
        target_angles=rng.uniform(-1, 1, (n_robots, 2)),
        reached=reached,
        convergence_step=conv,
        failure=failure,
        blocking=blocking,
        paths=rng.uniform(-1, 1, (steps + 1, n_robots, 2)),
        dt=1 / 30.0,
        wall_s=float(rng.random()),
    )


def run_random_field(model, seed, config):
    """Stand-in for ``astrobot_mnf.coordination.run_random_field``."""
    time.sleep(float(os.environ.get("FAKE_SOLVER_SLEEP", "0")))
    return fake_result(model.n_robots, seed, config.max_steps)


def plan_field(model, assignment, config):
    """Stand-in for ``astrobot_mnf.coordination.plan_field``."""
    return fake_result(model.n_robots, int(assignment.n_targets), config.max_steps)
