"""A conservative collision check of one robot's changed motion against its neighbours.

The shortcut search (:mod:`astrobot_mnf.trajectories.shortcut`) tries many changes to
one robot at a time. Re-running :func:`astrobot_mnf.collision.verify` on the whole
field for each try would be wasteful: only the pairs that involve the changed robot
can change. :class:`LocalCheck` measures exactly those pairs (its robot-robot
neighbours, its fiducials, the boundary) with
:func:`~astrobot_mnf.collision.pairs.pair_clearances` at every sample, and certifies
the motion between samples with the same Lipschitz bound as ``verify``: over an
interval whose pair motion bound is ``B``, the clearance stays above
``(c0 + c1 - B) / 2``. Intervals it cannot certify are bisected a few times; a piece
still uncertified is a rejection (conservative). The final word is always the full
``verify`` of the exported trajectory; this check only keeps the search honest.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.pairs import pair_clearances

#: Bisection depth for an uncertified interval before the change is rejected.
MAX_DEPTH = 10


class LocalCheck:
    """Clearance checks of robot ``i``'s new motion inside a fixed sampled field.

    Parameters
    ----------
    model : CollisionModel
    traj : ndarray, shape (K, N, 2)
        The current field (rad), offline robots already at their parked angles. It
        is read, never written: accept a change by writing into it yourself.
    margin : float
        Every measured clearance must be at least this (mm).
    """

    def __init__(self, model: CollisionModel, traj: np.ndarray, margin: float = 0.0):
        self.model, self.traj, self.margin = model, traj, float(margin)
        self.reach = np.stack([model.reach_alpha, model.reach_beta], axis=1)  # (N, 2)
        self.has_bd = model.field_radius is not None
        self.n_checks = 0

    def _pairs(self, i: int):
        m = self.model
        rr = np.flatnonzero((m.rr_pairs == i).any(axis=1))
        other = np.where(m.rr_pairs[rr, 0] == i, m.rr_pairs[rr, 1], m.rr_pairs[rr, 0])
        rf = np.flatnonzero(m.rf_pairs[:, 0] == i)
        bd = np.array([i] if self.has_bd else [], dtype=np.intp)
        return rr, other, rf, bd

    def _measure(self, ang, rr, rf, bd) -> np.ndarray:
        self.n_checks += 1
        c = pair_clearances(self.model, ang, rr, rf, bd, gradients=False)
        parts = [c.rr, c.rf] + ([c.bd] if self.has_bd else [])
        return np.concatenate(parts)

    def ok(self, i: int, start: int, column: np.ndarray) -> bool:
        """Whether robot ``i`` may follow ``column`` from sample ``start`` on.

        Parameters
        ----------
        i : int
            Robot index.
        start : int
            First sample the change touches (the sample before it is unchanged).
        column : ndarray, shape (K - start, 2)
            Robot ``i``'s new angles at samples ``start .. K-1``.

        Returns
        -------
        bool
            True when every pair of robot ``i`` keeps clearance ``>= margin`` at every
            sample and, certified by the motion bound, between samples.
        """
        traj = self.traj
        lo = max(start - 1, 0)
        new = np.concatenate([traj[lo:start, i], column])  # samples lo .. K-1 of robot i
        rr, other, rf, bd = self._pairs(i)
        others = traj[lo:, other]  # (S, n_rr, 2)
        # per-step motion bound of every pair: robot i's part plus the neighbour's
        bi = (np.abs(np.diff(new, axis=0)) * self.reach[i]).sum(-1)  # (S-1,)
        bo = (np.abs(np.diff(others, axis=0)) * self.reach[other]).sum(-1)  # (S-1, n_rr)
        n_f = len(rf) + len(bd)
        bound = np.concatenate([bi[:, None] + bo, np.repeat(bi[:, None], n_f, axis=1)], axis=1)
        # steps whose ends are both unchanged were certified with the field itself
        changed = (new != traj[lo:, i]).any(axis=1)
        step = changed[:-1] | changed[1:]
        sample = np.zeros(len(new), dtype=bool)
        sample[:-1] |= step
        sample[1:] |= step
        prev = None
        for s in np.flatnonzero(sample).tolist():
            ang = traj[lo + s].copy()
            ang[i] = new[s]
            c = self._measure(ang, rr, rf, bd)
            if (c < self.margin).any():
                return False
            if s > 0 and step[s - 1]:
                bad = np.flatnonzero(prev + c - bound[s - 1] <= 2 * self.margin)
                ends = new[s - 1 : s + 1]
                if bad.size and not self._bisect(
                    i, lo + s - 1, ends, prev, c, bound[s - 1], bad, (rr, rf, bd)
                ):
                    return False
            prev = c
        return True

    def _bisect(self, i, t, ends_i, c0, c1, bound, bad, rows) -> bool:
        """Certify pair columns ``bad`` over step ``t -> t+1`` by bisection."""
        a0, a1 = self.traj[t], self.traj[t + 1]
        n_rr = len(rows[0])
        stack = [(0.0, 1.0, c0[bad], c1[bad], bound[bad], bad, 1)]
        while stack:
            s0, s1, e0, e1, b, cols, depth = stack.pop()
            keep = e0 + e1 - b <= 2 * self.margin
            if not keep.any():
                continue
            if depth > MAX_DEPTH:
                return False
            cols, e0, e1, b = cols[keep], e0[keep], e1[keep], b[keep]
            sm = 0.5 * (s0 + s1)
            ang = a0 + sm * (a1 - a0)
            ang[i] = ends_i[0] + sm * (ends_i[1] - ends_i[0])
            rr_c = cols[cols < n_rr]
            f_c = cols[cols >= n_rr] - n_rr
            n_rf = len(rows[1])
            cm = self._measure(
                ang, rows[0][rr_c], rows[1][f_c[f_c < n_rf]], rows[2][f_c[f_c >= n_rf] - n_rf]
            )
            if (cm < self.margin).any():
                return False
            # _measure returns rr, rf, bd in that order, the order of ``cols``
            stack.append((sm, s1, cm, e1, b / 2, cols, depth + 1))
            stack.append((s0, sm, e0, cm, b / 2, cols, depth + 1))
        return True
