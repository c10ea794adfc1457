"""Confinement radius and the optimal confinement factor alpha-dagger.

The paper's confinement condition asks for the smallest alpha such that the
farthest non-target critical point (CP) of psi_i lies at distance r_i (the
confinement radius) from the target. The boundary CP q* depends on alpha, so the
transcendental equation is solved numerically here:

1. for a given alpha, find the CPs of psi_i as a function of q_i alone (the
   other agents frozen at their targets, as Algorithm 1 passes Q^t; the peer
   sum S_i frozen at its start value): evaluate psi on a grid over a window
   around the target, take the discrete local minima and refine them on
   nested sub-grids (vectorized over candidates);
2. f(alpha) = (farthest such CP from the target) - r_i, or -r_i if there is none;
3. bracket alpha (doubling from alpha_min) and find the switch with brentq.

Which CPs: with the 1/d^2 repulsion there is, for every alpha, a saddle just
beyond each object on the ray from the target (repulsion grows without bound
at the object, attraction wins far away), and it lies farther than the object,
hence outside W_r. Such saddles cannot be confined by any alpha, and gradient
descent leaves them under any perturbation (the paper's Morse relaxation). The
CPs that can trap an agent are the spurious local minima; those are what this
solver confines. See docs/method-mnf.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.potentials.confined import (
    inverse_square,
    psi_gradient,
    psi_value,
    wall_clearances,
    wall_repulsion,
)
from astrobot_mnf.potentials.params import MNFParams
from astrobot_mnf.scenes.base import Scene

ALPHA_MIN = 1.0 + 1e-6
ALPHA_MAX = 64.0


@dataclass(frozen=True)
class AgentField:
    """psi_i of one agent as a function of its own configuration, everything else frozen.

    Attributes
    ----------
    scene : Scene
    agent : int
    env : ndarray, shape (N, 2)
        Frozen configuration of the other agents.
    peer : float
        Frozen associative peer sum S_i.
    params : MNFParams
    lo, hi : ndarray, shape (2,)
        Search window (clipped to the agent's bounds).
    walls : bool
        Whether the walls of the agent's box are obstacles of psi (as ``MNF(walls=True)``).
    """

    scene: Scene
    agent: int
    env: np.ndarray
    peer: float
    params: MNFParams
    lo: np.ndarray
    hi: np.ndarray
    walls: bool = False

    def ingredients(self, qi: np.ndarray):
        """Error, repulsion sum and its gradient, and a free-space mask at (K, 2) points."""
        d, g = self.scene.probe(self.agent, qi, self.env)
        dd = np.maximum(d, self.params.d_floor)
        value, slope = inverse_square(dd)
        rsum = np.sum(value, axis=1)
        rgrad = np.einsum("kn,knc->kc", slope, g)
        free = np.all(d > 0, axis=1)
        if self.walls:
            s = self.scene
            lower, upper = s.lower[self.agent], s.upper[self.agent]
            inset = float(getattr(s, "agent_radius", 0.0))
            wsum, wgrad = wall_repulsion(qi, lower, upper, inset, self.params.d_floor)
            rsum, rgrad = rsum + wsum, rgrad + wgrad
            low, high = wall_clearances(qi, lower, upper, inset)
            free &= np.all(low > 0, axis=1) & np.all(high > 0, axis=1)
        return qi - self.scene.targets[self.agent], rsum, rgrad, free

    def value_and_grad(self, x: np.ndarray, alpha: float) -> tuple[float, np.ndarray]:
        """psi_i and its gradient at one configuration (for scipy)."""
        e, rsum, rgrad, _ = self.ingredients(x[None, :])
        peer = np.array([self.peer])
        v = psi_value(e, rsum, peer, alpha, self.params)[0]
        gr = psi_gradient(e, rsum, rgrad, peer, alpha, self.params)[0]
        return float(v), gr


def agent_field(
    scene: Scene,
    i: int,
    q0: np.ndarray,
    peer: float,
    params: MNFParams,
    margin: float = 2.0,
    walls: bool = False,
) -> AgentField:
    """The field of agent ``i`` with a window covering its start and its target.

    ``walls``: the box walls are obstacles of psi (:class:`AgentField`). The window
    is a square centred on the target with half-width ``max(|e_i(0)|, 3 r_i) +
    margin``, clipped to the agent's bounds.
    """
    t = scene.targets[i]
    r = float(scene.confinement_radius()[i])
    h = max(float(nm.norm(q0[i] - t)), 3.0 * min(r, 1e6)) + margin
    lo = np.maximum(t - h, scene.lower[i])
    hi = np.minimum(t + h, scene.upper[i])
    env = np.asarray(scene.targets, float)
    return AgentField(scene, i, env, float(peer), params, lo, hi, bool(walls))


class CriticalPointFinder:
    """Finds the non-target local minima of psi_i for any alpha (grid cached across alphas)."""

    def __init__(self, field: AgentField, grid: int = 41):
        self.field = field
        xs = np.linspace(field.lo[0], field.hi[0], grid)
        ys = np.linspace(field.lo[1], field.hi[1], grid)
        self.shape = (grid, grid)
        self.points = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
        self.spacing = max(xs[1] - xs[0], ys[1] - ys[0])
        self.e, self.rsum, self.rgrad, self.free = field.ingredients(self.points)

    def find(self, alpha: float, refine: bool = True) -> np.ndarray:
        """Non-target local minima of psi_i at ``alpha``, shape (C, 2).

        ``refine=False`` returns the grid points (within one cell), which is what
        the bracketing uses; the final check refines.
        """
        f = self.field
        v = psi_value(self.e, self.rsum, np.full(len(self.e), f.peer), alpha, f.params)
        v = np.where(self.free, v, np.inf).reshape(self.shape)
        core = v[1:-1, 1:-1]
        is_min = np.isfinite(core)
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                if dx or dy:
                    nb = v[1 + dx : v.shape[0] - 1 + dx, 1 + dy : v.shape[1] - 1 + dy]
                    is_min &= core < nb
        ij = np.argwhere(is_min) + 1
        starts = self.points.reshape(*self.shape, 2)[ij[:, 0], ij[:, 1]]
        t = f.scene.targets[f.agent]
        starts = starts[np.linalg.norm(starts - t, axis=1) > 2.0 * self.spacing]
        return self._refine(starts, alpha) if refine else starts

    def _refine(
        self, starts: np.ndarray, alpha: float, levels: int = 3, sub: int = 9
    ) -> np.ndarray:
        """Zoom in on each discrete minimum with nested sub-grids, all candidates at once.

        Each level evaluates a ``sub x sub`` grid spanning two cells around the
        current best point and moves to its minimum; three levels of 9 points
        shrink the error from one cell to about 1/64 of a cell. (A scipy minimize
        per candidate was 100x slower and no more useful for a distance test.)
        """
        f = self.field
        t = f.scene.targets[f.agent]
        x = np.asarray(starts, dtype=float).reshape(-1, 2)
        half = self.spacing
        offs = np.linspace(-1.0, 1.0, sub)
        offs = np.stack(np.meshgrid(offs, offs, indexing="ij"), axis=-1).reshape(-1, 2)
        for _ in range(levels):
            if len(x) == 0:
                break
            pts = np.clip(x[:, None, :] + half * offs[None, :, :], f.lo, f.hi).reshape(-1, 2)
            e, rsum, _, free = f.ingredients(pts)
            v = psi_value(e, rsum, np.full(len(e), f.peer), alpha, f.params)
            v = np.where(free, v, np.inf).reshape(len(x), -1)
            x = pts.reshape(len(x), -1, 2)[np.arange(len(x)), np.argmin(v, axis=1)]
            half /= (sub - 1) / 2.0
        keep = np.linalg.norm(x - t, axis=1) > 0.5 * self.spacing
        return np.unique(np.round(x[keep], 9), axis=0).reshape(-1, 2)


@dataclass(frozen=True)
class AlphaDagger:
    """Outcome of the alpha-dagger solve for one agent.

    Attributes
    ----------
    alpha : float
        Optimal confinement factor.
    radius : float
        Confinement radius r_i.
    farthest : float
        Distance of the farthest non-target CP from the target at ``alpha`` (0 if none).
    n_critical : int
        Number of non-target CPs found at ``alpha``.
    verified : bool
        Whether every CP found at ``alpha`` lies within ``radius``.
    cap : float
        Upper end of the search range used for this agent.
    """

    alpha: float
    radius: float
    farthest: float
    n_critical: int
    verified: bool
    cap: float = ALPHA_MAX


def solve_alpha_dagger(
    finder: CriticalPointFinder,
    radius: float,
    xtol: float = 1e-2,
    alpha_min: float = ALPHA_MIN,
    alpha_max: float = ALPHA_MAX,
    coarse: CriticalPointFinder | None = None,
) -> AlphaDagger:
    """Smallest alpha at which every non-target CP of psi_i lies within ``radius``.

    Parameters
    ----------
    finder : CriticalPointFinder
        The agent's CP finder.
    radius : float
        Confinement radius r_i.
    xtol : float
        Absolute and relative tolerance on alpha.
    alpha_min, alpha_max : float
        Search range; if even ``alpha_max`` does not confine, it is returned with
        ``verified=False``.
    coarse : CriticalPointFinder, optional
        A cheaper finder (e.g. every other point of the same grid). The search runs
        on it first; the fine finder then checks that alpha and, if a minimum it
        sees is still outside ``radius``, the search goes on from there on the fine
        grid. The answer is always checked on ``finder``.
    """
    t = finder.field.scene.targets[finder.field.agent]
    start = None
    if coarse is not None:
        start = solve_alpha_dagger(coarse, radius, xtol, alpha_min, alpha_max).alpha

    def farthest(alpha: float, refine: bool = False) -> tuple[float, int]:
        cps = finder.find(alpha, refine)
        if len(cps) == 0:
            return 0.0, 0
        return float(np.linalg.norm(cps - t, axis=1).max()), len(cps)

    def f(alpha: float) -> float:
        dist, n = farthest(alpha)
        return (dist - radius) if n else -radius

    if f(start or alpha_min) <= 0:
        alpha = start or alpha_min
    else:
        lo = start or alpha_min
        hi = min(max(2.0, 2.0 * lo) if lo > 1.5 else 2.0, alpha_max)
        while f(hi) > 0:
            lo, hi = hi, min(hi * 2.0, alpha_max)
            if lo >= alpha_max:
                dist, n = farthest(alpha_max, True)
                return AlphaDagger(alpha_max, radius, dist, n, bool(dist <= radius), alpha_max)
        from scipy.optimize import brentq  # only when alpha-dagger is solved

        alpha = brentq(f, lo, hi, xtol=xtol, rtol=xtol)
        # f is a step function of alpha (minima vanish in saddle-node pairs), so the
        # root brentq returns may sit just on the unconfined side: step over it.
        while f(alpha) > 0 and alpha < hi:
            alpha = min(alpha + xtol * max(1.0, alpha), hi)
    dist, n = farthest(alpha, True)
    return AlphaDagger(float(alpha), radius, dist, n, bool(dist <= radius), alpha_max)


def contact_cap(
    params: MNFParams,
    error: float,
    peer: float,
    clearance: float,
    alpha_max: float = 1024.0,
) -> float:
    """Largest alpha at which psi's repulsion still stops a head-on approach at ``clearance``.

    Larger alpha weakens the repulsive term (factor ``l2/a``), so a cap is needed
    for the confinement search. An agent at distance ``error`` from its target,
    driven by the attraction ``2 (l1 + l3 S) |e|`` with ``S = peer``, heading
    straight at one object, stops where that attraction equals the repulsion
    ``(2 l2 / a) |e|^(1/a) / d^3``. This returns the alpha at which that clearance d
    equals ``clearance`` (clipped to ``[1, alpha_max]``): above it, the agent may
    come closer than ``clearance`` to an object (one step of the coordinator, say).

    Parameters
    ----------
    params : MNFParams
    error : float
        |e_i| at which the approach happens (> 0); use the largest the agent sees.
    peer : float
        Associative sum S_i during the approach (its largest value is the worst case).
    clearance : float
        Smallest acceptable stopping clearance (> 0).
    alpha_max : float
        Hard upper bound.
    """
    e = max(float(error), 1e-9)
    need = params.lambda2 / (
        (params.lambda1 + params.lambda3 * peer) * (clearance * clearance * clearance)
    )

    def g(a: float) -> float:
        return a * float(nm.power(e, 1.0 - 1.0 / a)) - need

    if g(1.0) >= 0:
        return 1.0
    if g(alpha_max) <= 0:
        return float(alpha_max)
    from scipy.optimize import brentq

    return float(brentq(g, 1.0, alpha_max, xtol=1e-3))
