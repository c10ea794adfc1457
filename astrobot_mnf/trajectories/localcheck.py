"""A conservative collision check of one robot's changed motion against its neighbours.

The shortcut search (:mod:`astrobot_mnf.trajectories.shortcut`) tries many changes to
one robot at a time. Re-running :func:`astrobot_mnf.collision.verify` on the whole
field for each try would be wasteful: only the pairs that involve the changed robot
can change. :class:`LocalCheck` measures exactly those pairs (its robot-robot
neighbours, its obstacles, the boundary), at all changed samples at once with the
model's vectorized numpy clearances (which agree with FCL to 1e-9 mm), and certifies
the motion between samples with the same Lipschitz bound as ``verify``: over an
interval whose pair motion bound is ``B``, the clearance stays above
``(c0 + c1 - B) / 2``. Intervals it cannot certify are bisected a few times; a piece
still uncertified is a rejection (conservative). The final word is always the full
``verify`` of the exported trajectory; this check only keeps the search honest.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.model import Geometry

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
        self.regions = model.layout.joint_regions
        self.n_checks = 0
        self._robot = -1

    def _select(self, i: int) -> None:
        """The pairs of robot ``i``: columns rr (partner, i first?), then rf, then bd."""
        if i == self._robot:
            return
        m = self.model
        self.rr = np.flatnonzero((m.rr_pairs == i).any(axis=1))
        self.first = m.rr_pairs[self.rr, 0] == i
        self.other = np.where(self.first, m.rr_pairs[self.rr, 1], m.rr_pairs[self.rr, 0])
        self.rf = np.flatnonzero(m.rf_pairs[:, 0] == i)
        self.n_cols = len(self.rr) + len(self.rf) + int(self.has_bd)
        self._robot = i

    def partners(self, i: int) -> np.ndarray:
        """Indices of the robots that robot ``i`` has a neighbour pair with."""
        self._select(i)
        return self.other.copy()

    def _eval(self, i: int, cols: np.ndarray, ai: np.ndarray, ao: np.ndarray) -> np.ndarray:
        """Clearances of entries ``cols`` (M,) with robot ``i`` at ``ai`` (M, 2) and the
        rr partner at ``ao`` (M, 2) (ignored for obstacle and boundary columns)."""
        m, n_rr, n_rf = self.model, len(self.rr), len(self.rf)
        self.n_checks += 1
        out = np.empty(len(cols))
        sel = cols < n_rr
        if sel.any():
            c = cols[sel]
            gi = m.geometry(np.full(len(c), i), ai[sel])
            go = m.geometry(self.other[c], ao[sel])
            f = self.first[c]
            out[sel] = m.rr_eval(self.rr[c], _pick(f, gi, go), _pick(f, go, gi), False)[0]
        sel = (cols >= n_rr) & (cols < n_rr + n_rf)
        if sel.any():
            g = m.geometry(np.full(int(sel.sum()), i), ai[sel])
            out[sel] = m.rf_eval(self.rf[cols[sel] - n_rr], g, False)[0]
        sel = cols >= n_rr + n_rf
        if sel.any():
            idx = np.full(int(sel.sum()), i)
            out[sel] = m.boundary_eval(idx, m.geometry(idx, ai[sel]), False)[0]
        return out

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
            sample and, certified by the motion bound, between samples, and the robot
            stays out of its forbidden joint regions (exact, as ``verify`` checks them).
        """
        traj = self.traj
        self._select(i)
        lo = max(start - 1, 0)
        new = np.concatenate([traj[lo:start, i], column])  # samples lo .. K-1 of robot i
        # steps whose ends are both unchanged were certified with the field itself
        changed = (new != traj[lo:, i]).any(axis=1)
        step = changed[:-1] | changed[1:]
        if not step.any():
            return True
        if self.regions.has[i] and np.isfinite(self.regions.path_entry(i, new)).any():
            return False  # the new motion enters one of the robot's forbidden joint regions
        s_idx = np.flatnonzero(np.r_[step, False] | np.r_[False, step])
        others = traj[lo + s_idx][:, self.other]  # (S, n_rr, 2)
        n = self.n_cols
        cols = np.tile(np.arange(n), len(s_idx))
        rep = np.repeat(np.arange(len(s_idx)), n)
        ao = (
            others[rep, np.minimum(cols, max(len(self.rr) - 1, 0))]
            if len(self.rr)
            else (np.zeros((len(cols), 2)))
        )
        c = self._eval(i, cols, new[s_idx][rep], ao).reshape(len(s_idx), n)
        if (c < self.margin).any():
            return False
        # per-step motion bound of every column: robot i's part plus the rr partner's
        pos = np.full(len(new), -1)
        pos[s_idx] = np.arange(len(s_idx))
        st = np.flatnonzero(step)
        bi = (np.abs(new[st + 1] - new[st]) * self.reach[i]).sum(-1)
        o0, o1 = others[pos[st]], others[pos[st + 1]]
        bo = (np.abs(o1 - o0) * self.reach[self.other]).sum(-1)  # (n_st, n_rr)
        bound = np.concatenate([bi[:, None] + bo, np.repeat(bi[:, None], n - bo.shape[1], 1)], 1)
        c0, c1 = c[pos[st]], c[pos[st + 1]]
        r, k = np.nonzero(c0 + c1 - bound <= 2 * self.margin)
        if not r.size:
            return True
        return self._bisect(
            i, new[st[r]], new[st[r] + 1], o0[r], o1[r], k, c0[r, k], c1[r, k], bound[r, k]
        )

    def _bisect(self, i, n0, n1, o0, o1, cols, e0, e1, b) -> bool:
        """Certify the pieces (one pair column each, given by its end configurations)."""
        n_rr = len(self.rr)
        kk = np.minimum(cols, max(n_rr - 1, 0))
        s0, s1 = np.zeros(len(cols)), np.ones(len(cols))
        ar = np.arange(len(cols))
        for _ in range(MAX_DEPTH):
            sm = 0.5 * (s0 + s1)
            ai = n0 + sm[:, None] * (n1 - n0)
            ao = (o0[ar, kk] + sm[:, None] * (o1[ar, kk] - o0[ar, kk])) if n_rr else ai
            cm = self._eval(i, cols, ai, ao)
            if (cm < self.margin).any():
                return False
            b = b / 2
            # left piece [s0, sm], right piece [sm, s1]; keep the uncertified ones
            left = e0 + cm - b <= 2 * self.margin
            right = cm + e1 - b <= 2 * self.margin
            pick = np.r_[ar[left], ar[right]]
            if not pick.size:
                return True
            e0, e1 = np.r_[e0[left], cm[right]], np.r_[cm[left], e1[right]]
            s0, s1 = np.r_[s0[left], sm[right]], np.r_[sm[left], s1[right]]
            b = np.r_[b[left], b[right]]
            n0, n1, o0, o1, cols, kk = (x[pick] for x in (n0, n1, o0, o1, cols, kk))
            ar = np.arange(len(cols))
        return False


def _pick(mask: np.ndarray, a: Geometry, b: Geometry) -> Geometry:
    """Per entry, geometry ``a`` where ``mask`` else ``b``."""
    return Geometry(
        np.where(mask[:, None, None, None], a.seg, b.seg),
        np.where(mask[:, None], a.base, b.base),
        np.where(mask[:, None], a.elbow, b.elbow),
    )
