"""The compiled per-step core equals its numpy reference exactly (not just to a tolerance)."""

from __future__ import annotations

import numpy as np
import pytest

import astrobot_mnf as am
from astrobot_mnf.collision.pairs import ClearanceCache
from astrobot_mnf.coordination import RunConfig, run_random_field
from astrobot_mnf.coordination.direction import propose
from astrobot_mnf.coordination.direction_compiled import propose_compiled
from astrobot_mnf.coordination.guard import FALLBACKS, MARGIN, STAY, MotionGuard
from astrobot_mnf.coordination.guard_compiled import compiled_guard_step
from astrobot_mnf.coordination.guarded import make_potential
from astrobot_mnf.coordination.nearpairs import near_pairs
from astrobot_mnf.potentials.compiled import CompiledMNFGradient
from astrobot_mnf.scenes.astrobots import AstrobotScene
from astrobot_mnf.targets import assign_targets


@pytest.fixture(scope="module", params=["sdss-v-like", "desi-petal-like"])
def field(request):
    layout = am.load_layout(request.param)
    model = am.collision_model(layout)
    goal = assign_targets(model, am.random_targets(layout, seed=2))
    return model, goal


def _between(model, goal, rng):
    """Configurations on the way from the targets to the fold, some robots stopped."""
    t = rng.uniform(0, 1, (model.n_robots, 1))
    q = goal.angles + t * (model.arrays.parked - goal.angles)
    live = rng.uniform(size=model.n_robots) < 0.7
    return q, live


def test_mnf_gradient_is_bit_identical(field):
    model, goal = field
    rng = np.random.default_rng(0)
    for k in range(5):
        scene = AstrobotScene(model, model.arrays.parked, length_scale=1.0 + k % 2)
        pot = make_potential(RunConfig(), model.n_robots)
        pot.prepare(scene, goal.angles)
        q, live = _between(model, goal, rng)
        scene.set_live(live)
        m = scene.measure(q)
        ref = pot.gradient(q, scene.to_distances(m))
        np.testing.assert_array_equal(CompiledMNFGradient(pot, scene.scale)(q, m), ref)


def test_proposed_moves_are_bit_identical(field):
    model, goal = field
    rng = np.random.default_rng(1)
    scene = AstrobotScene(model, model.arrays.parked)
    for _ in range(10):
        q, moving = _between(model, goal, rng)
        q[:5] = scene.lower[:5]  # joints at their limits
        grad = rng.normal(size=q.shape) * rng.choice([0.0, 1e-3, 1.0], size=q.shape)
        escaping = rng.uniform(size=len(q)) < 0.1
        esc = rng.normal(size=q.shape) * 0.01
        goals = np.where(rng.uniform(size=(len(q), 1)) < 0.2, q + 1e-3, model.arrays.parked)
        args = (q, grad, np.array([1.0, 3.0]), scene.lower, scene.upper, goals, 0.0175,
                moving, escaping, esc)  # fmt: skip
        np.testing.assert_array_equal(propose_compiled(*args), propose(*args))


def test_compiled_guard_equals_the_numpy_guard(field):
    model, goal = field
    rng = np.random.default_rng(2)
    cache = ClearanceCache(model)
    compiled = MotionGuard(model, cache)
    reference = MotionGuard(model, cache)
    compiled._compiled_step = compiled_guard_step  # whatever ASTROBOT_MNF_KERNEL says
    reference._compiled_step = None  # the numpy reference (near_pairs, then _settle)
    reach = np.stack([model.reach_alpha, model.reach_beta], axis=1)
    levels = np.zeros(len(FALLBACKS), int)
    near = 0
    for k in range(16):
        q, moving = _between(model, goal, rng)
        cache.refresh(q)
        # from tiny steps (nothing near: the fast path) to large ones (deep fallbacks,
        # starved pairs)
        step = rng.normal(size=q.shape) * [1e-4, 1e-2, 0.05, 0.3][k % 4]
        prop = np.where(moving[:, None], q + step, q)
        got_q, got_level = compiled(q, prop, moving)
        ref_q, ref_level = reference(q, prop, moving)
        np.testing.assert_array_equal(got_q, ref_q)
        np.testing.assert_array_equal(got_level, ref_level)
        levels += np.bincount(ref_level[moving], minlength=len(FALLBACKS))
        near += len(near_pairs(model, moving, prop - q, reach, cache, MARGIN)[0])
    # the cases exercise the fast path, the fallbacks and standing still
    assert near > 0 and levels[0] > 0 and levels[1:STAY].sum() > 0 and levels[STAY] > 0


def test_whole_field_equals_the_numpy_reference(monkeypatch):
    model = am.collision_model(am.load_layout("demo-19"))
    fast = run_random_field(model, 4, RunConfig())
    monkeypatch.setenv("ASTROBOT_MNF_KERNEL", "numpy")
    ref = run_random_field(model, 4, RunConfig())
    np.testing.assert_array_equal(fast.paths, ref.paths)
    assert fast.verification["min_clearance"] == ref.verification["min_clearance"]
