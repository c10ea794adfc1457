"""The MNF's wall term (``MNF(walls=True)``): the paper treats the boundary as an obstacle."""

from __future__ import annotations

import numpy as np
import pytest

from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.potentials import MNF, MNFParams
from astrobot_mnf.potentials.confined import wall_clearances, wall_repulsion
from astrobot_mnf.potentials.confinement import agent_field
from astrobot_mnf.potentials.scene_grid import SceneGrid
from astrobot_mnf.scenes.points import PointScene


def _scene():
    targets = np.array([[1.0, 1.0], [5.0, 3.0], [8.0, 5.0]])
    return PointScene(targets, np.array([[4.0, 4.5]]), (10.0, 6.0), 0.2, 0.4)


def test_wall_repulsion_is_one_inverse_square_per_wall():
    q = np.array([[1.2, 0.7]])
    rsum, grad = wall_repulsion(q, np.zeros(2), np.array([10.0, 6.0]), 0.2, 1e-3)
    d = np.array([1.0, 0.5, 8.6, 5.1])  # x-low, y-low, x-high, y-high clearances
    assert rsum[0] == pytest.approx(np.sum(1 / d**2))
    assert grad[0] == pytest.approx([-2 / 1.0**3 + 2 / 8.6**3, -2 / 0.5**3 + 2 / 5.1**3])
    low, high = wall_clearances(q, np.zeros(2), np.array([10.0, 6.0]), 0.2)
    assert low[0] == pytest.approx([1.0, 0.5]) and high[0] == pytest.approx([8.6, 5.1])


def test_mnf_wall_gradient_matches_finite_differences():
    scene = _scene()
    q = np.array([[2.5, 0.55], [6.0, 2.0], [9.5, 4.0]])
    pot = MNF(MNFParams(alpha=3.0), walls=True)
    pot.prepare(scene, q)
    grad = pot.gradient(q, scene.distances(q))
    h = 1e-6
    for i in range(3):
        for k in range(2):
            qp, qm = q.copy(), q.copy()
            qp[i, k] += h
            qm[i, k] -= h
            fd = (pot.value(qp, scene.distances(qp))[i] - pot.value(qm, scene.distances(qm))[i]) / (
                2 * h
            )
            assert grad[i, k] == pytest.approx(fd, rel=1e-5, abs=1e-6)


def test_walls_push_an_agent_off_the_wall_and_are_off_by_default():
    scene = _scene()
    q = np.array([[7.0, 0.3], [6.0, 2.5], [9.0, 4.0]])  # agent 0 0.1 from the low-y wall
    plain = MNF(MNFParams(alpha=3.0))
    walled = MNF(MNFParams(alpha=3.0), walls=True)
    for p in (plain, walled):
        p.prepare(scene, q)
    dist = scene.distances(q)
    g0, g1 = plain.gradient(q, dist), walled.gradient(q, dist)
    assert not plain.walls and np.linalg.norm(q[0] - scene.targets[0]) > walled.radius[0]
    # descent direction -grad: the wall term adds a push in +y
    assert -g1[0, 1] > -g0[0, 1] + 100.0
    assert walled.value(q, dist)[0] > plain.value(q, dist)[0]


def test_scene_grid_and_agent_field_agree_on_the_wall_term():
    scene = _scene()
    params = MNFParams()
    grid = SceneGrid(scene, 0.1, params.d_floor, walls=True)
    field = agent_field(scene, 0, scene.targets, 0.0, params, walls=True)
    pts, rsum, free, _ = grid.window(0, field.lo, field.hi)
    _, rsum_f, _, free_f = field.ingredients(pts.reshape(-1, 2))
    ok = free.reshape(-1)
    assert np.array_equal(ok, free_f)
    assert np.allclose(rsum.reshape(-1)[ok], rsum_f[ok], rtol=1e-12)
    # points within an agent radius of a wall are in contact
    assert not free[0, :].any() and free.any()


def test_the_tables_mnf_has_the_walls_like_the_dnf():
    setup = sc.TABLE1[0]
    assert sc.MNF_WALLS and sc.DNF_BASELINE.walls
    assert ex.confined_mnf(setup).walls
    from astrobot_mnf.paper.sweep import potential

    assert potential(setup, 0, 8.0).walls and potential(setup, 0, "paper").walls
