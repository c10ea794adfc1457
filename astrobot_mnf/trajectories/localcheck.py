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

#: Robots whose partners' geometry :class:`LocalCheck` keeps (a group move checks its
#: members in turn).
CACHED_ROBOTS = 4

#: Step offsets (from the first changed step) of the chunks :meth:`LocalCheck.ok` checks
#: in turn.
CHUNKS = (0, 16, 64, 256, 2**62)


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
        #: robots whose pair with the checked robot failed the last rejected check
        #: (its first contact; empty when an obstacle or the boundary failed it)
        self.blockers: list[int] = []
        self._robot = -1
        self._caches: dict[int, tuple] = {}  # robot -> its partners' geometry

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

    def pair_clearances(self, i: int, j: int, ai: np.ndarray, aj: np.ndarray) -> np.ndarray:
        """Clearances (mm) of neighbours ``i`` and ``j`` at angles ``ai`` and ``aj``
        (M, 2) each: at those configurations only, nothing certified between them (a
        cheap filter before :meth:`ok`); ``inf`` when they are not neighbours."""
        self._select(i)
        k = np.flatnonzero(self.other == j)
        if not k.size:
            return np.full(len(ai), np.inf)
        return self._eval(i, np.full(len(ai), int(k[0])), ai, aj)

    def sample_clearances(
        self, i: int, column: np.ndarray, every: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """Clearances (mm) of robot ``i`` at ``column`` (its samples ``1 .. K-1``) from
        each of its pairs as the field stands at those samples, at every ``every``-th
        sample only and nothing certified between them (a cheap filter before
        :meth:`ok`).

        Returns
        -------
        clearances : ndarray, shape (ceil((K - 1) / every), n_pairs)
        partners : ndarray of int, shape (n_pairs,)
            The robot of each rr column, -1 for obstacles and the boundary.
        """
        self._select(i)
        at = np.arange(0, len(column), every)
        n, m = self.n_cols, len(at)
        cols = np.tile(np.arange(n), m)
        rep = np.repeat(np.arange(m), n)
        c = self._eval(i, cols, column[at], None, 1 + at[rep], rep).reshape(m, n)
        return c, np.r_[self.other, np.full(n - len(self.rr), -1)]

    def _field(self, c: np.ndarray, rows: np.ndarray) -> Geometry:
        """Geometry of the rr partners ``c`` (column indices) at samples ``rows`` of the
        field, from a cache of every partner at every sample (kept for the last
        :data:`CACHED_ROBOTS` robots checked); the columns of partners whose motion has
        changed since are recomputed."""
        cols = self.traj[:, self.other]  # (K, n_rr, 2)
        cache = self._caches.pop(self._robot, None)
        if cache is None:
            stale = np.arange(len(self.other))
            K, n = cols.shape[:2]
            cache = (
                np.full_like(cols, np.nan),
                np.empty((K, n, 2, 2, 2)),
                np.empty((K, n, 2)),
                np.empty((K, n, 2)),
            )
        else:
            stale = np.flatnonzero((cols != cache[0]).any(axis=(0, 2)))
        self._caches[self._robot] = cache  # most recently used last
        while len(self._caches) > CACHED_ROBOTS:
            self._caches.pop(next(iter(self._caches)))
        ang, seg, base, elbow = cache
        for k in stale.tolist():  # only partners that moved since the last check
            g = self.model.geometry(np.full(len(cols), self.other[k]), cols[:, k])
            ang[:, k], seg[:, k], base[:, k], elbow[:, k] = cols[:, k], g.seg, g.base, g.elbow
        return Geometry(seg[rows, c], base[rows, c], elbow[rows, c])

    def _eval(self, i, cols, ai, ao, rows=None, inv=None) -> np.ndarray:
        """Clearances of entries ``cols`` (M,) with robot ``i`` at ``ai`` (M, 2) and the
        rr partner at ``ao`` (M, 2) (ignored for obstacle and boundary columns).

        With ``rows`` (M,), the partners stand at those samples of the field (``ao`` is
        not read); with ``inv`` (M,), ``ai`` holds distinct rows and entry ``e`` has
        robot ``i`` at ``ai[inv[e]]`` (one sample serves all the robot's columns).
        """
        m, n_rr, n_rf = self.model, len(self.rr), len(self.rf)
        self.n_checks += 1
        out = np.empty(len(cols))
        own = m.geometry(np.full(len(ai), i), ai)
        if inv is not None:
            own = _take(own, inv)
        sel = cols < n_rr
        if sel.any():
            c = cols[sel]
            gi = _take(own, sel)
            go = m.geometry(self.other[c], ao[sel]) if rows is None else self._field(c, rows[sel])
            f = self.first[c]
            out[sel] = m.rr_eval(self.rr[c], _pick(f, gi, go), _pick(f, go, gi), False)[0]
        sel = (cols >= n_rr) & (cols < n_rr + n_rf)
        if sel.any():
            out[sel] = m.rf_eval(self.rf[cols[sel] - n_rr], _take(own, sel), False)[0]
        sel = cols >= n_rr + n_rf
        if sel.any():
            idx = np.full(int(sel.sum()), i)
            out[sel] = m.boundary_eval(idx, _take(own, sel), False)[0]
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
        # chunks in time order, the first ones short: most rejected changes collide
        # soon after they start, and a rejection needs only its first failing chunk
        edges = np.flatnonzero(step)
        first = edges[0]
        for a, b in zip(CHUNKS[:-1], CHUNKS[1:], strict=True):
            part = np.zeros_like(step)
            part[first + a : first + b] = step[first + a : first + b]
            if part.any() and not self._ok_steps(i, lo, new, part):
                return False
        return True

    def _ok_steps(self, i: int, lo: int, new: np.ndarray, step: np.ndarray) -> bool:
        """The certificate of :meth:`ok` over the steps ``step`` (mask over ``new``)."""
        traj = self.traj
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
        rows = lo + s_idx[rep]
        c = self._eval(i, cols, new[s_idx], ao, rows, rep).reshape(len(s_idx), n)
        if (c < self.margin).any():
            row = int(np.argmax((c < self.margin).any(axis=1)))  # the first contact
            return self._blocked(np.flatnonzero(c[row] < self.margin))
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
                return self._blocked(cols[cm < self.margin])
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
        return self._blocked(cols)

    def _blocked(self, cols: np.ndarray) -> bool:
        """Record the robots of the failing columns (:attr:`blockers`); False."""
        rr = np.unique(cols[cols < len(self.rr)])
        self.blockers = self.other[rr].tolist()
        return False


def _take(g: Geometry, sel: np.ndarray) -> Geometry:
    return Geometry(g.seg[sel], g.base[sel], g.elbow[sel])


def _pick(mask: np.ndarray, a: Geometry, b: Geometry) -> Geometry:
    """Per entry, geometry ``a`` where ``mask`` else ``b``."""
    return Geometry(
        np.where(mask[:, None, None, None], a.seg, b.seg),
        np.where(mask[:, None], a.base, b.base),
        np.where(mask[:, None], a.elbow, b.elbow),
    )
