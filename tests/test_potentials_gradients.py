"""Finite-difference checks of the analytic gradients of psi, omega and the DNF."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from astrobot_mnf.potentials import DNF, MNF, Association, DNFParams, MNFParams
from astrobot_mnf.scenes.points import PointScene


def _scene(seed):
    rng = np.random.default_rng(seed)
    targets = rng.uniform(1, 9, (4, 2))
    obstacles = rng.uniform(1, 9, (3, 2))
    q = rng.uniform(1, 9, (4, 2))
    return PointScene(targets, obstacles, (10, 10), 0.05, 0.1), q


def _own_fd(pot, scene, q, h=1e-6):
    """Central differences of each agent's own potential w.r.t. its own q_i."""
    n = len(q)
    g = np.zeros((n, 2))
    for i in range(n):
        for k in range(2):
            qp, qm = q.copy(), q.copy()
            qp[i, k] += h
            qm[i, k] -= h
            g[i, k] = (
                pot.value(qp, scene.distances(qp))[i] - pot.value(qm, scene.distances(qm))[i]
            ) / (2 * h)
    return g


def _far_enough(scene, q):
    d = scene.distances(q)
    return d.pair.min() > 0.2 and d.obstacle.min() > 0.2


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.floats(1.5, 8.0))
def test_psi_gradient_matches_finite_differences(seed, alpha):
    scene, q = _scene(seed)
    if not _far_enough(scene, q):
        return
    if np.any(scene.confinement_radius() <= 0):
        return
    pot = MNF(MNFParams(lambda2=2.0, lambda3=0.01, alpha=alpha), Association.total(4))
    pot.prepare(scene, q)
    pot.radius = np.full(4, 1e-9)  # psi everywhere: test the confined function itself
    num = _own_fd(pot, scene, q)
    ana = pot.gradient(q, scene.distances(q))
    np.testing.assert_allclose(ana, num, rtol=1e-4, atol=1e-5)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_omega_gradient_matches_finite_differences(seed):
    scene, q = _scene(seed)
    if np.any(scene.confinement_radius() <= 0):
        return
    pot = MNF(MNFParams(alpha=2.0), Association.none(4))
    pot.prepare(scene, q)
    pot.radius = np.full(4, 1e9)  # omega everywhere
    np.testing.assert_allclose(
        pot.gradient(q, scene.distances(q)), _own_fd(pot, scene, q), rtol=1e-5, atol=1e-6
    )


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.floats(1.0, 4.0))
def test_dnf_gradient_matches_finite_differences(seed, k):
    scene, q = _scene(seed)
    if not _far_enough(scene, q):
        return
    pot = DNF(DNFParams(k=k, sensing_radius=2.0))
    pot.prepare(scene, q)
    num = _own_fd(pot, scene, q, h=1e-7)
    np.testing.assert_allclose(pot.gradient(q, scene.distances(q)), num, rtol=1e-4, atol=1e-7)


def test_mnf_switches_to_kernel_inside_confinement_region():
    scene, q = _scene(2)
    assert np.all(scene.confinement_radius() > 0)
    pot = MNF(MNFParams(alpha=2.0, beta=10.0))
    q = scene.targets + np.array([1e-3, 0.0])
    pot.prepare(scene, q)
    g = pot.gradient(q, scene.distances(q))
    np.testing.assert_allclose(np.linalg.norm(g, axis=1), 10.0)
