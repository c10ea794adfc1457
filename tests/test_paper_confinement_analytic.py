"""The alpha-dagger solver against an independent critical-point search on an analytic case.

One point agent with its target at (4, 5) and two point obstacles at (7, 5 -+ 0.6):
behind the pair (seen from the target) psi has a pocket minimum on the axis y = 5
for alpha in a window (about 5.4 to 30 here): at alpha near 1 the repulsion is so
strong that the balance point lies far behind the pair, where it is a saddle; as
alpha grows it moves in, becomes a minimum, and vanishes in a saddle-node pair.
The independent search below writes psi by hand, finds the roots of d(psi)/dx on
the axis with brentq, classifies them with a finite-difference Hessian, and bisects
alpha for the disappearance of the minimum; none of it uses the library's psi.

The window is also a counterexample to the paper's Theorem 1 ("confined for all
alpha >= alpha-dagger"): psi is confined at alpha = 1 and not at alpha = 10.
"""

import numpy as np
import pytest
from scipy.optimize import brentq

from astrobot_mnf.potentials import MNFParams
from astrobot_mnf.potentials.confinement import (
    agent_field,
    contact_cap,
    solve_alpha_dagger,
)
from astrobot_mnf.potentials.scene_grid import GridCriticalPointFinder, SceneGrid
from astrobot_mnf.scenes.points import PointScene

TARGET = np.array([4.0, 5.0])
OBSTACLES = np.array([[7.0, 4.4], [7.0, 5.6]])
L1, L2 = 0.4, 12.0


def psi(x, y, a):
    """psi by hand: l1 |e|^2 + (l2/a) |e|^(1/a) sum_j 1/d_j^2 (no peers)."""
    e = np.hypot(x - TARGET[0], y - TARGET[1])
    rep = sum(1.0 / ((x - ox) ** 2 + (y - oy) ** 2) for ox, oy in OBSTACLES)
    return L1 * e**2 + (L2 / a) * e ** (1.0 / a) * rep


def axis_minima(a, h=1e-4):
    """Local minima of psi on y = 5 beyond the obstacles (x in (7, 11.9])."""
    xs = np.linspace(7.001, 11.9, 4000)

    def dpsi(x):
        return (psi(x + h, 5.0, a) - psi(x - h, 5.0, a)) / (2 * h)

    d = dpsi(xs)
    out = []
    for k in np.flatnonzero((d[:-1] < 0) & (d[1:] > 0)):  # - to +: a minimum along x
        x = brentq(dpsi, xs[k], xs[k + 1], xtol=1e-10)
        hxx = (psi(x + h, 5, a) - 2 * psi(x, 5, a) + psi(x - h, 5, a)) / h**2
        hyy = (psi(x, 5 + h, a) - 2 * psi(x, 5, a) + psi(x, 5 - h, a)) / h**2
        if hxx > 0 and hyy > 0:  # symmetric about y = 5, so hxy = 0
            out.append(x)
    return out


def independent_upper_end(inside=10.0, outside=64.0):
    """The alpha at which the pocket minimum vanishes, by bisection."""
    lo, hi = inside, outside
    assert axis_minima(lo) and not axis_minima(hi)
    while hi - lo > 1e-4 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if axis_minima(mid) else (lo, mid)
    return hi


@pytest.fixture(scope="module")
def solver():
    scene = PointScene([TARGET], OBSTACLES, (12.0, 10.0))
    q0 = np.array([[10.5, 5.0]])
    params = MNFParams(lambda1=L1, lambda2=L2, lambda3=0.0)
    grid = SceneGrid(scene, 0.02, params.d_floor)
    field = agent_field(scene, 0, q0, 0.0, params)
    return GridCriticalPointFinder(field, grid), float(scene.confinement_radius()[0])


def test_finder_sees_the_same_minima_as_the_independent_search(solver):
    finder, r = solver
    assert r == pytest.approx(np.hypot(3.0, 0.6))
    for a in (1.0 + 1e-6, 3.0, 8.0, 15.0, 25.0, 64.0):
        expected = axis_minima(a)
        cps = finder.find(a)
        assert len(cps) == len(expected), a
        for cp, x in zip(cps, expected, strict=True):
            np.testing.assert_allclose(cp, [x, 5.0], atol=0.02)
            assert x - TARGET[0] > r  # outside W_r: a minimum that must be confined


def test_solver_matches_independent_search(solver):
    finder, r = solver
    a_ind = independent_upper_end()
    # From inside the window, the solver must find the window's upper end.
    sol = solve_alpha_dagger(finder, r, xtol=1e-3, alpha_min=10.0)
    assert sol.verified and sol.n_critical == 0
    assert sol.alpha == pytest.approx(a_ind, rel=0.01)
    # From the default start the first alpha tried (1 + 1e-6) is already confined.
    assert solve_alpha_dagger(finder, r).alpha == pytest.approx(1.0)


def test_theorem_1_fails_here(solver):
    finder, _ = solver
    assert len(finder.find(1.0 + 1e-6)) == 0 and len(finder.find(10.0)) == 1


def test_coarse_to_fine_agrees(solver):
    finder, r = solver
    scene = finder.field.scene
    coarse_grid = SceneGrid(scene, 0.02, 1e-3).subsampled(2)
    coarse = GridCriticalPointFinder(finder.field, coarse_grid)
    fine = solve_alpha_dagger(finder, r, xtol=1e-3, alpha_min=10.0)
    both = solve_alpha_dagger(finder, r, xtol=1e-3, alpha_min=10.0, coarse=coarse)
    assert both.verified and both.alpha == pytest.approx(fine.alpha, rel=0.02)


def test_contact_cap_solves_its_equation():
    p = MNFParams(lambda1=0.4, lambda2=15.0, lambda3=1e-4)
    e, s, c = 20.0, 3000.0, 0.2
    a = contact_cap(p, e, s, c)
    # At the cap, attraction 2 (l1 + l3 S) e equals the repulsion (2 l2 / a) e^(1/a) / c^3.
    attraction = 2 * (p.lambda1 + p.lambda3 * s) * e
    repulsion = 2 * p.lambda2 / a * e ** (1 / a) / c**3
    assert repulsion == pytest.approx(attraction, rel=1e-3)
    assert contact_cap(p, e, s, c / 2) > a  # a closer stop allows a larger alpha
    assert contact_cap(p, e, 0.0, 1e-3) == 1024.0  # clipped to the hard cap
