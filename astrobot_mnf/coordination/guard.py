"""The collision guard: no executed step collides, at the samples or between them.

A step of robot i from ``q_old`` to ``q_new`` (joint-linear) moves each of its
capsule-axis points by at most ``B_i = |da| R_alpha,i + |db| R_beta,i``. For a pair
with end clearances ``c0`` and ``c1`` the clearance during the step is at least
``(c0 + c1 - B_i - B_j) / 2`` (for an obstacle or the boundary, ``B_j = 0``). The
guard accepts a set of moves only when every pair involving a moving robot has
``c1 > m`` and ``c0 + c1 - B > 2 m`` with ``m = min(margin, c0 / 4) > 0``, so the
executed trajectory is collision-free by construction, and ``verify`` certifies it
with the same bound.

Moves that fail fall back, robot by robot, through :data:`FALLBACKS`: the same
move at half and a quarter of the length (the motion bound shrinks with the step
while the clearances stay, so short steps pass where the bound is loose), a
beta-only and an alpha-only move, short single-joint moves, moves of 2^-6 down to
2^-20 of the step, and finally standing still. Both robots of a conflicting pair fall
back together; if both end up standing still, the lower index tries again alone. A
pair closer than the margin keeps a quarter of its own clearance as margin. Only pairs
whose robots changed their candidate move are evaluated again.

Robots with forbidden joint regions have their proposed move shortened first
(``joint_regions.RegionLimit.clip``) so that the fallback the guard picks enters no
region (see that module).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from astrobot_mnf import kernels
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.pairs import ClearanceCache, pair_clearances
from astrobot_mnf.coordination.joint_regions import RegionLimit
from astrobot_mnf.coordination.nearpairs import near_pairs

#: Clearance (mm) the guard keeps at and between samples.
MARGIN = 1e-3
#: Fallback moves as fractions of the proposed (alpha, beta) step; the last is "stay".
FALLBACKS = np.array(
    [
        (1.0, 1.0),
        (0.5, 0.5),
        (0.25, 0.25),
        (0.0, 1.0),
        (1.0, 0.0),
        (0.0, 0.25),
        (0.25, 0.0),
        (1 / 16, 1 / 16),
        (0.0, 1 / 16),
        (1 / 16, 0.0),
    ]
    # then ever shorter moves, down to 2^-20 of a step: a pair that
    # starts c0 apart needs steps of about c0 / B to pass the bound
    + [(math.ldexp(1.0, -k), math.ldexp(1.0, -k)) for k in range(6, 21, 2)]
    + [(0.0, 0.0)]
)
STAY = len(FALLBACKS) - 1


class Guard(Protocol):
    """What every planner asks before it executes a step (cf. OMPL's MotionValidator).

    ``guard(q_old, q_prop, moving)`` returns the configuration actually reached and,
    per agent, the index of the move it made (0: the proposed move; larger: a
    degraded one; the meaning of the levels is the guard's own).
    """

    def __call__(
        self, q_old: np.ndarray, q_prop: np.ndarray, moving: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]: ...


class Unguarded:
    """The guard of the paper's point scenes: every proposed move is accepted (level 0)."""

    def __call__(self, q_old, q_prop, moving):
        """Accept ``q_prop`` as it is."""
        return q_prop, np.zeros(len(q_prop), dtype=int)


class MotionGuard:
    """Accept, degrade or refuse the proposed moves of one step.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout.
    clearances : callable
        ``clearances(rr_idx, rf_idx, bd_idx)`` -> clearances (mm) at the current
        configuration of those pairs, as a tuple ``(rr, rf, bd)``; the planner keeps
        it up to date (a :class:`~astrobot_mnf.collision.pairs.ClearanceCache`).
    margin : float
        Clearance (mm) kept at and between samples.
    """

    def __init__(self, model: CollisionModel, clearances, margin: float = MARGIN):
        self.model = model
        self.clearances = clearances
        # the compiled guard reads the cache's arrays; any other callable gets numpy
        self._compiled_step = None
        if isinstance(clearances, ClearanceCache) and kernels.compiled():
            from astrobot_mnf.coordination.guard_compiled import compiled_guard_step

            self._compiled_step = compiled_guard_step
        self.margin = float(margin)
        self.reach = np.stack([model.reach_alpha, model.reach_beta], axis=1)
        self.has_bd = model.field_radius is not None
        self.regions = RegionLimit.of(model)  # None: no robot has a forbidden region

    def __call__(
        self, q_old: np.ndarray, q_prop: np.ndarray, moving: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the accepted configuration and the fallback level of each robot.

        Parameters
        ----------
        q_old : ndarray, shape (N, 2)
            Current, collision-free configuration.
        q_prop : ndarray, shape (N, 2)
            Proposed configuration (rows of non-moving robots equal ``q_old``).
        moving : ndarray of bool, shape (N,)
            Robots that propose a move. ``self.clearances`` must hold the
            clearances at ``q_old`` of every pair that involves one.

        Returns
        -------
        q_new : ndarray, shape (N, 2)
        level : ndarray of int, shape (N,)
            Index into :data:`FALLBACKS` of the move each robot made (``STAY``: none).
        """
        if self.regions is None:
            return self._step(q_old, q_prop, moving)
        # forbidden joint regions (joint_regions.py): the move clipped along its own
        # ray; a robot whose beta- or alpha-only fallback came near a region is made
        # careful (all three rays clipped) and the step is guarded again
        careful = np.zeros(len(q_old), bool)
        while True:
            q_new, level = self._step(
                q_old, self.regions.clip(q_old, q_prop, moving, careful), moving
            )
            caught = self.regions.entered(q_old, q_new) & ~careful
            if not caught.any():
                return q_new, level
            careful |= caught

    def _step(self, q_old, q_prop, moving):
        """One guarded step without regions (compiled or the numpy reference)."""
        if self._compiled_step is not None:  # the same result in one call (guard_compiled.py)
            return self._compiled_step(
                self.model, q_old, q_prop, moving, self.reach, self.clearances, self.margin,
                FALLBACKS,
            )  # fmt: skip
        m = self.model
        n = m.n_robots
        c_old = self.clearances
        step = q_prop - q_old
        # Pairs farther apart than both robots can move are safe for every fallback
        # (fallbacks only shorten moves): c1 >= c0 - B, so c0 - B > margin gives
        # c1 > margin and c0 + c1 - B > 2 margin. Only the near pairs are evaluated.
        rr_all, rf_all, bd_near = near_pairs(m, moving, step, self.reach, c_old, self.margin)
        if not (rr_all.size or rf_all.size or bd_near.any()):
            # nothing near: every proposed move stands (the same arithmetic as cands[0])
            level = np.where(moving, 0, STAY)
            return q_old + FALLBACKS[level] * step, level
        cands = q_old[None] + FALLBACKS[:, None, :] * step[None]  # (L, N, 2)
        level = np.where(moving, 0, STAY)
        ctx = (q_old, cands, rr_all, rf_all, bd_near, c_old)
        level = self._settle(level, moving, *ctx)
        for _ in range(2):
            starved = moving & (level == STAY)
            if not starved.any():
                break
            # Both robots of a pair can be starved: each alone could take a short
            # step, but not both at once. One robot of every such pair (the lower
            # index) tries again while its partner stands still.
            pr = m.rr_pairs[rr_all]
            both = starved[pr].all(axis=1)
            chosen = starved.copy()
            chosen[pr[both].max(axis=1)] = False
            level = self._settle(np.where(chosen, 0, level), chosen, *ctx)
        return cands[level, np.arange(n)], level

    def _settle(self, level, dirty, q_old, cands, rr_all, rf_all, bd_near, c_old):
        """Bump levels until no evaluated pair violates the bound; STAY for all on failure."""
        m = self.model
        n = m.n_robots
        rows = np.arange(n)
        bad_rr = np.zeros(len(m.rr_pairs), bool)
        bad_rf = np.zeros(len(m.rf_pairs), bool)
        bad_bd = np.zeros(n, bool)
        pr = m.rr_pairs[rr_all]
        for _ in range(len(FALLBACKS) * n + 1):
            q_try = cands[level, rows]
            disp = np.abs(q_try - q_old)
            mov = (disp[:, 0] != 0) | (disp[:, 1] != 0)
            bound = (disp * self.reach).sum(axis=1)
            rr_idx = rr_all[dirty[pr[:, 0]] | dirty[pr[:, 1]]]
            rf_idx = rf_all[dirty[m.rf_pairs[rf_all, 0]]]
            bd_idx = np.flatnonzero(dirty & bd_near)
            c1 = pair_clearances(m, q_try, rr_idx, rf_idx, bd_idx)
            c0 = c_old(rr_idx, rf_idx, bd_idx)
            i, j = m.rr_pairs[rr_idx, 0], m.rr_pairs[rr_idx, 1]
            moved_pair = mov[i] | mov[j]
            bad_rr[rr_idx] = moved_pair & self._bad(c0[0], c1.rr, bound[i] + bound[j])
            f = m.rf_pairs[rf_idx, 0]
            bad_rf[rf_idx] = mov[f] & self._bad(c0[1], c1.rf, bound[f])
            if self.has_bd:
                bad_bd[bd_idx] = mov[bd_idx] & self._bad(c0[2], c1.boundary, bound[bd_idx])
            bump = np.zeros(n, dtype=bool)
            if bad_rr.any():
                # both robots of a violating pair shorten their moves: conflicts are
                # resolved symmetrically (a priority order that made one robot give
                # way completely left interlocked pairs stuck, see docs/method-astrobots.md)
                bump[m.rr_pairs[bad_rr, 0]] = True
                bump[m.rr_pairs[bad_rr, 1]] = True
            bump[m.rf_pairs[bad_rf, 0]] = True
            bump |= bad_bd
            bump &= mov
            if not bump.any():
                return level
            level = np.where(bump, level + 1, level)
            for _ in range(len(FALLBACKS)):  # skip fallbacks that do not move
                same = bump & (level < STAY) & (cands[level, rows] == q_old).all(axis=1)
                if not same.any():
                    break
                level = np.where(same, level + 1, level)
            dirty = bump
        return np.full(n, STAY)

    def _bad(self, c0: np.ndarray, c1: np.ndarray, bound: np.ndarray) -> np.ndarray:
        # a pair already closer than the margin (a target with a tiny clearance) keeps
        # a quarter of its clearance as margin: with a fixed margin it could never separate,
        # since c0 + c1 - B > 2 margin needs c0 > margin when B exceeds the gain
        m = np.minimum(self.margin, 0.25 * c0)
        return (c1 <= m) | (c0 + c1 - bound <= 2 * m)
