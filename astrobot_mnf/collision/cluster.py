"""Clearances of a small cluster of robots at many configurations, everyone else frozen.

The residual-cluster planner (``coordination/local_cluster.py``) and the boxed-in
certificate (``collision/reachability.py``) both ask the same questions of a few robots
whose neighbours stand still: is this configuration free, is this straight joint move
free?

- :meth:`ClusterSpace.clearances` measures every pair that involves a cluster robot
  (robot-robot, robot-obstacle, boundary) at many cluster configurations in one
  vectorized call (the model's numpy kernels, no per-pair Python loop).
- :meth:`ClusterSpace.edge_free` is the motion validator, with the bound of
  ``collision/verify.py``: a robot moving by ``(da, db)`` moves no capsule point farther
  than ``|da| R_alpha + |db| R_beta``, so an interval whose end clearances ``c0, c1``
  satisfy ``c0 + c1 > B`` (the pair's bound) is free between its ends. An edge is cut
  into intervals no longer than :data:`EDGE_RES_RAD` per joint and accepted only if
  every interval of every pair is certified: accepted edges are collision-free, not
  merely sampled.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.collision.model import CollisionModel, Geometry
from astrobot_mnf.collision.pairs import live_pairs

#: Longest joint move (rad) of one certified interval of an edge (0.25 deg).
EDGE_RES_RAD = float(np.radians(0.25))
#: Clearance (mm) every accepted configuration keeps from every pair.
MARGIN_MM = 1e-3


def _take(g: Geometry, rows: np.ndarray) -> Geometry:
    return Geometry(g.seg[rows], g.base[rows], g.elbow[rows])


class Box(NamedTuple):
    """The region searched: per cluster robot and joint, the lower and upper angle (rad)."""

    lo: np.ndarray  #: (k, 2)
    hi: np.ndarray  #: (k, 2)


class ClusterSpace:
    """Validity of configurations of the cluster ``robots`` with the others at ``frozen``.

    Parameters
    ----------
    model : CollisionModel
    frozen : ndarray, shape (N, 2)
        Angles of every robot (the cluster's rows are ignored); offline robots are put
        at their parked angles.
    robots : ndarray of int, shape (k,)
        The cluster (online robot indices).
    static : bool
        Measure only what never moves: obstacles, the boundary (for robots that can
        reach it) and offline robots (robot-robot pairs with an online robot outside
        the cluster are left out).
    """

    def __init__(
        self, model: CollisionModel, frozen: np.ndarray, robots: np.ndarray, static: bool = False
    ):
        self.model = model
        self.robots = np.asarray(robots, dtype=np.intp)
        self.frozen = model.prepare(frozen).copy()
        live = np.zeros(model.n_robots, bool)
        live[self.robots] = True
        pos = np.full(model.n_robots, -1, dtype=np.intp)
        pos[self.robots] = np.arange(len(self.robots))
        pairs = live_pairs(model, live)
        if static:
            rr = model.rr_pairs[pairs.rr]
            fixed = ~model.online[rr] | live[rr]
            pairs = pairs._replace(rr=pairs.rr[fixed.all(axis=1)])
            if model.field_radius is not None:  # robots that cannot reach the boundary
                b = model.arrays.base[pairs.bd]
                far = nm.hypot(b[:, 0], b[:, 1]) + model.reach_alpha[pairs.bd]
                pairs = pairs._replace(bd=pairs.bd[far >= model.field_radius])
        self.pairs = pairs
        i, j = model.rr_pairs[self.pairs.rr, 0], model.rr_pairs[self.pairs.rr, 1]
        self._rr_ij = (i, j, pos[i], pos[j])
        self._rf_i = model.rf_pairs[self.pairs.rf, 0]
        self._rf_pos = pos[self._rf_i]
        self._bd_pos = pos[self.pairs.bd]
        # the frozen robots the pairs involve: their capsules, computed once
        sides = np.concatenate([i, j, self._rf_i])
        still = np.unique(sides[pos[sides] < 0])
        self._frozen_row = np.zeros(model.n_robots, dtype=np.intp)
        self._frozen_row[still] = np.arange(len(still))
        self._frozen_geometry = model.geometry(still, self.frozen[still])
        self.reach = np.stack([model.reach_alpha, model.reach_beta], axis=1)[self.robots]
        self.n_evals = 0

    @property
    def k(self) -> int:
        """Number of cluster robots."""
        return len(self.robots)

    def _sides(self, m: int, robot: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Rows (M * R,) into :meth:`_geometry`'s stack of R pair sides at M configurations:
        the cluster robot at configuration m, or the frozen robot after them."""
        frozen = m * self.k + self._frozen_row[robot]
        moving = np.arange(m)[:, None] * self.k + p[None]
        return np.where(p[None] >= 0, moving, frozen[None]).reshape(-1)

    def _geometry(self, qs: np.ndarray) -> Geometry:
        """Capsules of the cluster at every configuration, then of every frozen robot."""
        m = len(qs)
        g = self.model.geometry(np.tile(self.robots, m), qs.reshape(-1, 2))
        f = self._frozen_geometry
        return Geometry(*(np.concatenate([a, b]) for a, b in zip(g, f, strict=True)))

    def clearances(self, qs: np.ndarray) -> np.ndarray:
        """Clearances (mm), shape (M, R), of every cluster pair at cluster configurations
        ``qs`` (M, k, 2): robot-robot rows, then robot-obstacle, then boundary."""
        qs = np.asarray(qs, float).reshape(-1, self.k, 2)
        m, model = len(qs), self.model
        self.n_evals += m
        g = self._geometry(qs)
        i, j, pi, pj = self._rr_ij
        gi, gj = (_take(g, self._sides(m, r, p)) for r, p in ((i, pi), (j, pj)))
        parts = [model.rr_eval(np.tile(self.pairs.rr, m), gi, gj, False)[0].reshape(m, -1)]
        gf = _take(g, self._sides(m, self._rf_i, self._rf_pos))
        parts.append(model.rf_eval(np.tile(self.pairs.rf, m), gf, False)[0].reshape(m, -1))
        if model.field_radius is not None:
            gb = _take(g, self._sides(m, self.pairs.bd, self._bd_pos))
            bd, _ = model.boundary_eval(np.tile(self.pairs.bd, m), gb, False)
            parts.append(bd.reshape(m, -1))
        return np.concatenate(parts, axis=1)

    def bounds(self, dq: np.ndarray) -> np.ndarray:
        """Motion bound (mm), shape (M, R), of every pair for cluster joint moves ``dq``
        (M, k, 2): the sum over the pair's cluster robots of ``|da| R_alpha + |db| R_beta``."""
        dq = np.abs(np.asarray(dq, float).reshape(-1, self.k, 2))
        b = dq[..., 0] * self.reach[:, 0] + dq[..., 1] * self.reach[:, 1]  # (M, k)
        b = np.concatenate([b, np.zeros((len(b), 1))], axis=1)  # column -1: frozen, 0
        i, j, pi, pj = self._rr_ij
        return np.concatenate([b[:, pi] + b[:, pj], b[:, self._rf_pos], b[:, self._bd_pos]], 1)

    def free(self, qs: np.ndarray) -> np.ndarray:
        """Boolean (M,): every cluster pair keeps :data:`MARGIN_MM` at each configuration."""
        return np.all(self.clearances(qs) > MARGIN_MM, axis=1)

    def edge_free(self, a: np.ndarray, b: np.ndarray) -> bool:
        """The straight joint-space segment ``a -> b`` (k, 2) is certified collision-free."""
        n = max(1, int(np.ceil(np.abs(b - a).max() / EDGE_RES_RAD)))
        t = np.linspace(0.0, 1.0, n + 1)[:, None, None]
        qs = a[None] + t * (b - a)[None]
        c = self.clearances(qs)
        if not np.all(c > MARGIN_MM):
            return False
        bound = self.bounds(((b - a) / n)[None])[0]
        return bool(np.all(c[:-1] + c[1:] - bound > 2 * MARGIN_MM))

    def met(self, row: int) -> str:
        """What row ``row`` of :meth:`clearances` measures the cluster against, for
        messages: ``"robot 12"``, ``"fiducial 3"``, ``"boundary"``."""
        n_rr, n_rf = len(self.pairs.rr), len(self.pairs.rf)
        if row < n_rr:
            i, j, pi, _ = self._rr_ij
            other = j[row] if pi[row] >= 0 else i[row]
            return f"robot {int(self.model.arrays.ids[other])}"
        if row < n_rr + n_rf:
            o = self.model.obstacle_of(self.model.rf_pairs[self.pairs.rf[row - n_rr], 1])
            return f"{o.kind} {int(o.id)}"
        return "boundary"
