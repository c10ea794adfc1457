"""Astrobot coordination: scene, guard, descent, field planning, directions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.collision.pairs import ClearanceCache, robots_in_collision
from astrobot_mnf.coordination import (
    MotionGuard,
    RunConfig,
    plan_field,
    plan_transition,
    run_random_field,
)
from astrobot_mnf.coordination.gradient import CoordinatorConfig, coordinate
from astrobot_mnf.coordination.guard import STAY
from astrobot_mnf.coordination.outcome import FAILURES
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import preset_layout
from astrobot_mnf.potentials import MNF, MNFParams
from astrobot_mnf.scenes.astrobots import AstrobotScene
from astrobot_mnf.targets import assign_targets, random_targets


@pytest.fixture(scope="module")
def model():
    return CollisionModel(preset_layout("demo-19"))


@pytest.fixture(scope="module")
def field(model):
    return assign_targets(model, random_targets(model, 5))


def test_scene_gradients_match_finite_differences(model, field):
    scene = AstrobotScene(model, model.arrays.fold, length_scale=2.0)
    q = field.angles
    d = scene.distances(q)
    h = 1e-6
    for k in range(2):
        dq = np.zeros_like(q)
        dq[:, k] = h
        # move every robot: pair gradient = grad_i . dq_i + grad_j . dq_j
        fd = (scene.distances(q + dq).pair - scene.distances(q - dq).pair) / (2 * h)
        ok = d.pair > 0.05
        np.testing.assert_allclose(
            fd[ok], (d.pair_grad_i[:, k] + d.pair_grad_j[:, k])[ok], atol=1e-5
        )


def test_scene_live_pairs_only(model, field):
    scene = AstrobotScene(model, model.arrays.fold)
    live = np.zeros(model.n_robots, bool)
    live[0] = True
    scene.set_live(live)
    d = scene.distances(field.angles)
    involved = (model.rr_pairs == 0).any(axis=1)
    assert np.isfinite(d.pair[involved]).all() and np.isinf(d.pair[~involved]).all()


def test_confinement_radius_is_object_free(model):
    scene = AstrobotScene(model, model.arrays.fold)
    r = scene.confinement_radius()
    assert np.all(r > 0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        u = rng.normal(size=(model.n_robots, 2))
        u *= (0.999 * r / np.linalg.norm(u, axis=1))[:, None]
        # each robot alone displaced within its radius, the others folded
        for i in range(0, model.n_robots, 5):
            q = model.arrays.fold.copy()
            q[i] += u[i]
            assert not robots_in_collision(model, q).any()


def test_mnf_runs_unchanged_on_astrobot_scene(model, field):
    """The paper's MNF, unchanged, on the joint-space scene: its gradient is the
    derivative of its value (each robot's own, the others held), by central differences,
    and the paper's Algorithm 1 (``coordinate``, unguarded) drives it from the targets to
    the fold: the same bits twice, every robot home, no contact on the way."""
    scene = AstrobotScene(model, model.arrays.fold)
    mnf = MNF(MNFParams(lambda1=1.0, lambda2=1.0, alpha=2.0))
    mnf.prepare(scene, field.angles)
    q = field.angles
    g = mnf.gradient(q, scene.distances(q))
    outside = np.linalg.norm(q - model.arrays.fold, axis=1) > mnf.radius
    assert outside.sum() >= 10  # the psi branch is what is checked
    h = 1e-6
    fd = np.zeros_like(q)
    for k in range(2):
        for i in np.flatnonzero(outside):
            qu, qd = q.copy(), q.copy()
            qu[i, k] += h
            qd[i, k] -= h
            vu = mnf.value(qu, scene.distances(qu))[i]
            vd = mnf.value(qd, scene.distances(qd))[i]
            fd[i, k] = (vu - vd) / (2 * h)
    np.testing.assert_allclose(g[outside], fd[outside], rtol=1e-5, atol=1e-6)

    def run():
        s = AstrobotScene(model, model.arrays.fold)
        potential = MNF(MNFParams(lambda1=1.0, lambda2=1.0, alpha=2.0))
        return coordinate(s, potential, CoordinatorConfig(), q)

    res, again = run(), run()
    np.testing.assert_array_equal(res.paths, again.paths)  # deterministic, bit for bit
    np.testing.assert_array_equal(res.convergence_step, again.convergence_step)
    np.testing.assert_array_equal(res.paths[0], q)
    # measured: all 19 robots reach the fold, the last after 127 steps (0.3 s)
    assert res.reached.all() and set(res.failure) == {""}
    # within the tolerance an arrival is snapped onto its target: exactly home
    np.testing.assert_array_equal(res.paths[-1], model.arrays.fold)
    for i in range(model.n_robots):  # each one stays put once it has arrived
        c = res.convergence_step[i]
        assert 0 < c <= res.steps
        assert (res.paths[c:, i] == res.paths[-1, i]).all()
    # clearance along the path: every sample (the compiled pair kernel) and, provably,
    # between samples (verify); measured minimum 0.135 mm
    assert res.collisions == 0
    assert not any(robots_in_collision(model, qt).any() for qt in res.paths)
    report = verify(model, res.paths)
    assert report.ok and report.min_clearance >= 0.0


def test_guard_never_accepts_a_colliding_step(model):
    cache = ClearanceCache(model)
    guard = MotionGuard(model, cache)
    arr = model.arrays
    rng = np.random.default_rng(1)
    i, j = model.rr_pairs[0]
    q0 = arr.fold.copy()
    # point i at j's base; the proposed step of j swings into i
    base_dir = arr.base[j] - arr.base[i]
    q0[i] = [np.arctan2(base_dir[1], base_dir[0]) % (2 * np.pi), 0.0]
    if robots_in_collision(model, q0).any():
        q0[i, 1] = 0.9
    assert not robots_in_collision(model, q0).any()
    for _ in range(30):
        prop = q0 + rng.uniform(-0.2, 0.2, q0.shape)
        moving = np.ones(model.n_robots, bool)
        cache.refresh(q0)
        q1, level = guard(q0, prop, moving)
        assert verify(model, np.stack([q0, q1])).ok
        assert np.all((level == STAY) == np.all(q1 == q0, axis=1))


def test_reverse_field_complete_and_verified(model, field):
    res = plan_field(model, field, RunConfig())
    assert res.collisions == 0 and res.verification["ok"]
    assert res.completeness == 1.0
    np.testing.assert_array_equal(res.paths[0], model.arrays.fold)
    np.testing.assert_allclose(res.paths[-1][res.has_target], field.angles[res.has_target])
    step = np.abs(np.diff(res.paths, axis=0)).max()
    assert step <= np.radians(1.0) + 1e-12
    assert (res.convergence_step[res.reached] > 0).all()


def test_deterministic(model):
    a = run_random_field(model, 3, RunConfig())
    b = run_random_field(model, 3, RunConfig())
    np.testing.assert_array_equal(a.paths, b.paths)


# Robots (of the 19 with targets) each method brings to its target on this field,
# measured: forward 18 (robot 6 deadlocks), dnf 19, association none 19, association 3
# 19. Plans are the same bits everywhere (docs/reproducibility.md), so the bound is the
# measured count itself: a planner that loses one robot fails, a better one passes.
MIN_REACHED = {"forward": 18, "dnf": 19, "none": 19, "3": 19}


@pytest.mark.parametrize(
    "kw",
    [{"direction": "forward"}, {"method": "dnf"}, {"association": "none"}, {"association": "3"}],
    ids=["forward", "dnf", "association-none", "association-3"],
)
def test_other_methods_are_collision_free(model, field, kw):
    config = dataclasses.replace(RunConfig(), max_steps=600, **kw)
    res = plan_field(model, field, config)
    # the method asked for is the one that ran
    assert res.strategy["direction"] == config.direction
    assert res.strategy["method"] == res.method == config.method
    np.testing.assert_array_equal(res.paths[0], model.arrays.fold)
    # every recorded configuration is collision-free (the pair kernel, all pairs, the
    # boundary included), and the whole path between samples too (verify, FCL)
    colliding = [t for t, q in enumerate(res.paths) if robots_in_collision(model, q).any()]
    assert colliding == [], f"steps with a collision: {colliding[:10]}"
    report = verify(model, res.paths)
    assert res.collisions == 0 and report.ok and report.min_clearance >= 0.0
    # reached robots end on their targets; whatever failed is reported with a reason
    np.testing.assert_array_equal(res.paths[-1][res.reached], field.angles[res.reached])
    failed = res.has_target & ~res.reached
    assert set(res.failure[failed]) <= set(FAILURES) and all(res.failure[failed] != "")
    assert all(res.failure[res.reached] == "")
    assert res.completeness == res.reached.sum() / res.has_target.sum()
    assert res.has_target.sum() == 19
    assert res.reached.sum() >= MIN_REACHED[next(iter(kw.values()))]


def test_field_to_field(model):
    a = assign_targets(model, random_targets(model, 1))
    b = assign_targets(model, random_targets(model, 2))
    res = plan_transition(model, a, b, RunConfig())
    assert res.collisions == 0
    np.testing.assert_allclose(res.paths[0][a.has_target], a.angles[a.has_target])
    np.testing.assert_allclose(res.paths[-1][res.reached], b.angles[res.reached])


def test_offline_robot_is_an_obstacle():
    from astrobot_mnf.layout import layout_from_dict, layout_to_dict

    doc = layout_to_dict(preset_layout("demo-19"))
    doc["robots"][0]["offline"] = True
    doc["robots"][0]["offline_angles"] = [30.0, 150.0]
    lay = layout_from_dict(doc)
    m = CollisionModel(lay)
    res = run_random_field(m, 4, RunConfig())
    assert res.collisions == 0
    assert not res.has_target[0]
    np.testing.assert_allclose(
        res.paths[:, 0], np.broadcast_to(np.radians([30.0, 150.0]), res.paths[:, 0].shape)
    )


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"method": "rrt"}, "method"),
        ({"step_deg": 0}, "step_deg"),
        ({"max_steps": 0}, "max_steps"),
        ({"association": "some"}, "association"),
        ({"mnf": "strong"}, "mnf: expected a MNFParams"),
    ],
)
def test_bad_config(kw, name):
    with pytest.raises(InputError, match=name):
        RunConfig(**kw)


def test_config_dict_round_trip():
    c = RunConfig(method="dnf", seed=4)
    assert RunConfig.from_dict(c.to_dict()) == c
    with pytest.raises(InputError, match="unknown setting"):
        RunConfig.from_dict({"speed": 3})


def test_targets_overlapping_a_waiting_fold_are_dropped(model):
    from astrobot_mnf.coordination.field import _drop_displaced

    arr = model.arrays
    i, j = model.rr_pairs[0]
    d = arr.base[j] - arr.base[i]
    targets = arr.fold.copy()
    targets[i] = [np.arctan2(d[1], d[0]) % (2 * np.pi), 0.0]  # i stretched over j's base
    assert robots_in_collision(model, targets).any()
    keep = np.zeros(model.n_robots, bool)
    keep[i] = True  # j gave up its target and waits folded
    failure = np.full(model.n_robots, "", dtype=object)
    out = _drop_displaced(model, targets, arr.fold, keep, failure)
    assert not out[i] and failure[i] == "displaced"


def test_regression_dropped_fold_collision():
    # batch field 25 of seed 0 once reported a verified collision: a robot that gave up
    # its target waited folded on top of a neighbour's target
    m = CollisionModel(preset_layout("sdss-v-like"))
    res = run_random_field(m, 2145829404, RunConfig())
    assert res.collisions == 0 and res.verification["ok"]
    np.testing.assert_array_equal(res.paths[0], m.arrays.fold)


def test_probe_matches_generic_probe(model, field):
    from astrobot_mnf.scenes.base import Scene

    scene = AstrobotScene(model, model.arrays.fold, length_scale=1.5)
    rng = np.random.default_rng(2)
    for i in (0, 4, 11):
        qi = field.angles[i] + rng.uniform(-0.2, 0.2, (5, 2))
        fast_d, fast_g = scene.probe(i, qi, field.angles)
        slow_d, slow_g = Scene.probe(scene, i, qi, field.angles)
        np.testing.assert_allclose(fast_d, slow_d, atol=1e-12)
        np.testing.assert_allclose(fast_g, slow_g, atol=1e-12)


def test_alpha_dagger_on_astrobots(model, field):
    """``mnf.alpha=None`` solves alpha-dagger per robot instead of the fixed alpha = 2.

    Measured on this field: all 19 robots reach, in 342 steps with 5 escapes; the fixed
    alpha = 2 plans 365 steps without escapes. The outcome is deterministic.
    """
    res = plan_field(model, field, RunConfig(max_steps=500).with_values({"mnf.alpha": None}))
    fixed = plan_field(model, field, RunConfig(max_steps=500))
    assert res.strategy["method"] == "mnf"
    # the solved alphas steer: not the fixed-alpha plan under another name
    assert res.steps != fixed.steps or not np.array_equal(res.paths, fixed.paths)
    assert int(res.has_target.sum()) == 19 and int(res.reached.sum()) == 19
    assert res.completeness == 1.0 and set(res.failure) == {""}
    np.testing.assert_array_equal(res.paths[0], model.arrays.fold)
    np.testing.assert_array_equal(res.paths[-1][res.reached], field.angles[res.reached])
    assert not any(robots_in_collision(model, q).any() for q in res.paths)
    assert res.collisions == 0 and verify(model, res.paths).ok


def test_guard_separates_a_pair_that_starts_almost_touching(model):
    from scipy.optimize import brentq

    arr = model.arrays
    i, j = model.rr_pairs[0]
    d = arr.base[j] - arr.base[i]
    q = arr.fold.copy()
    heading = np.arctan2(d[1], d[0]) % (2 * np.pi)
    p = np.flatnonzero((model.rr_pairs == [i, j]).all(axis=1))[0]

    def gap(beta, q=q):
        qq = q.copy()
        qq[i] = [heading, beta]
        return model.clearances(qq, gradients=False).rr[p] - 2e-4

    q[i] = [heading, brentq(gap, 0.0, np.pi)]  # 0.2 micrometre from robot j
    cache = ClearanceCache(model)
    guard = MotionGuard(model, cache)
    moving = np.zeros(model.n_robots, bool)
    moving[[i, j]] = True
    traj = [q.copy()]
    for _ in range(40):
        c = model.clearances(q)
        cache.refresh(q)
        step = np.zeros_like(q)
        # both push straight apart at full speed, which the motion bound forbids at first
        step[i] = np.sign(c.rr_grad_i[p]) * np.radians(1.0)
        step[j] = np.sign(c.rr_grad_j[p]) * np.radians(1.0)
        q, _ = guard(q, q + step, moving)
        traj.append(q.copy())
    assert model.clearances(q, gradients=False).rr[p] > 0.5
    assert verify(model, np.array(traj)).ok


def test_config_nests_the_potential_parameters():
    from astrobot_mnf.potentials import DNFParams, MNFParams

    c = RunConfig()
    assert c.mnf == MNFParams(lambda1=1.0, lambda2=1.0, lambda3=0.001, beta=10.0, alpha=2.0)
    assert c.dnf == DNFParams(k=2.0, sensing_radius=3.0)
    flat = c.to_dict()
    assert flat["mnf.lambda2"] == 1.0 and flat["dnf.sensing_radius"] == 3.0
    assert "mnf" not in flat and "lambda2" not in flat
    assert RunConfig.from_dict(flat) == c
    strong = c.with_values({"mnf.lambda2": 3.0, "max_steps": 10})
    assert strong.mnf.lambda2 == 3.0 and strong.mnf.alpha == 2.0 and strong.max_steps == 10
    # files written before the nesting name the same settings flat
    old = RunConfig.from_dict({"lambda2": 3.0, "confinement": None, "dnf_sensing_mm": 2.0})
    assert (old.mnf.lambda2, old.mnf.alpha, old.dnf.sensing_radius) == (3.0, None, 2.0)
    with pytest.raises(InputError, match=r"mnf\.alpha: the confinement factor must be > 1"):
        c.with_values({"mnf.alpha": 0.5})
    with pytest.raises(InputError, match="unknown setting 'mnf.gamma'"):
        c.with_values({"mnf.gamma": 1.0})
    with pytest.raises(InputError, match="unknown setting 'mnf'"):
        c.with_values({"mnf": 1.0})
