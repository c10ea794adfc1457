"""The collision guard: no executed step collides, at the samples or between them.

A step of robot i from ``q_old`` to ``q_new`` (joint-linear) moves each of its
capsule-axis points by at most ``B_i = |da| R_alpha,i + |db| R_beta,i``. For a pair
with end clearances ``c0`` and ``c1`` the clearance during the step is at least
``(c0 + c1 - B_i - B_j) / 2`` (for a fiducial or the boundary, ``B_j = 0``). The
guard accepts a set of moves only when every pair involving a moving robot has
``c1 > margin`` and ``c0 + c1 - B > 2 margin``, so the executed trajectory is
collision-free by construction, and ``verify`` certifies it with the same bound.

Moves that fail fall back, robot by robot, to a beta-only move, an alpha-only move,
and finally to standing still. In a conflict between two moving robots, the one
with the lower priority falls back first.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.planning.pairs import pair_clearances

#: Clearance (mm) the guard keeps at and between samples.
MARGIN = 1e-3
FULL, BETA_ONLY, ALPHA_ONLY, STAY = 0, 1, 2, 3


class MotionGuard:
    """Accept, degrade or refuse the proposed moves of one step.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout.
    margin : float
        Clearance (mm) kept at and between samples.
    """

    def __init__(self, model: CollisionModel, margin: float = MARGIN):
        self.model = model
        self.margin = float(margin)
        self.reach = np.stack([model.reach_alpha, model.reach_beta], axis=1)
        self.has_bd = model.field_radius is not None

    def __call__(self, q_old: np.ndarray, q_prop: np.ndarray, moving: np.ndarray,
                 priority: np.ndarray, c_old) -> tuple[np.ndarray, np.ndarray]:
        """Return the accepted configuration and the fallback level of each robot.

        Parameters
        ----------
        q_old : ndarray, shape (N, 2)
            Current, collision-free configuration.
        q_prop : ndarray, shape (N, 2)
            Proposed configuration (rows of non-moving robots equal ``q_old``).
        moving : ndarray of bool, shape (N,)
            Robots that propose a move.
        priority : ndarray, shape (N,)
            Larger moves first in conflicts.
        c_old : callable
            ``c_old(rr_idx, rf_idx, bd_idx)`` -> clearances at ``q_old`` of those pairs
            (mm), as a tuple ``(rr, rf, bd)``.

        Returns
        -------
        q_new : ndarray, shape (N, 2)
        level : ndarray of int, shape (N,)
            0 full move, 1 beta only, 2 alpha only, 3 stayed.
        """
        m = self.model
        n = m.n_robots
        cands = np.stack([q_prop, np.column_stack([q_old[:, 0], q_prop[:, 1]]),
                          np.column_stack([q_prop[:, 0], q_old[:, 1]]), q_old])
        level = np.where(moving, FULL, STAY)
        rows = np.arange(n)
        for _ in range(4 * n + 1):
            q_try = cands[level, rows]
            disp = np.abs(q_try - q_old)
            mov = disp.any(axis=1)
            if not mov.any():
                return q_try, level
            bound = (disp * self.reach).sum(axis=1)
            rr_idx = np.flatnonzero(mov[m.rr_pairs].any(axis=1))
            rf_idx = np.flatnonzero(mov[m.rf_pairs[:, 0]])
            bd_idx = np.flatnonzero(mov)
            c1 = pair_clearances(m, q_try, rr_idx, rf_idx, bd_idx)
            c0 = c_old(rr_idx, rf_idx, bd_idx)
            i, j = m.rr_pairs[rr_idx, 0], m.rr_pairs[rr_idx, 1]
            bad_rr = self._bad(c0[0], c1.rr, bound[i] + bound[j])
            bad_rf = self._bad(c0[1], c1.rf, bound[m.rf_pairs[rf_idx, 0]])
            bump = np.zeros(n, dtype=bool)
            if bad_rr.any():
                bi, bj = i[bad_rr], j[bad_rr]
                # both moving: the lower priority gives way; else the moving one
                pick_i = mov[bi] & (~mov[bj] | (priority[bi] < priority[bj])
                                    | ((priority[bi] == priority[bj]) & (bi > bj)))
                bump[np.where(pick_i, bi, bj)] = True
            bump[m.rf_pairs[rf_idx[bad_rf], 0]] = True
            if self.has_bd:
                bump[bd_idx[self._bad(c0[2], c1.bd, bound[bd_idx])]] = True
            bump &= mov
            if not bump.any():
                return q_try, level
            level = np.where(bump, level + 1, level)
            for _ in range(2):  # skip fallbacks that equal standing still
                same = bump & (level < STAY) & (cands[level, rows] == q_old).all(axis=1)
                level = np.where(same, level + 1, level)
        return q_old.copy(), np.full(n, STAY)

    def _bad(self, c0: np.ndarray, c1: np.ndarray, bound: np.ndarray) -> np.ndarray:
        return (c1 <= self.margin) | (c0 + c1 - bound <= 2 * self.margin)
