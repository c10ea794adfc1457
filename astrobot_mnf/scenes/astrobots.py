"""``AstrobotScene``: two-arm robots in joint space, seen through the scene interface.

Each agent's configuration is its ``(alpha, beta)`` in radians; its "distance" to a
neighbour or a fixed obstacle is the arm-capsule clearance from the collision engine,
divided by ``length_scale`` (mm) so that the potentials see a dimensionless number;
the gradient is the clearance gradient w.r.t. the robot's own joints (mm/rad,
divided by the same scale). The field boundary, when the layout has one, is one
more obstacle per robot. Joint limits are the box bounds.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.pairs import (
    Measurement,
    all_clearances,
    live_pairs,
    pair_clearances,
)
from astrobot_mnf.scenes.base import Scene, SceneDistances

#: Clearance reported for pairs that are not evaluated (no live robot in them).
FAR = np.inf


class AstrobotScene(Scene):
    """Robots of a layout in joint space, with goals and a set of live robots.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout.
    goals : ndarray, shape (N, 2)
        Joint-space goal of every robot (rad): the targets going forward, the fold
        in reverse.
    length_scale : float
        Clearance unit (mm) the potentials see.

    Notes
    -----
    Only pairs with at least one *live* robot (``set_live``) are evaluated; the
    others read as infinitely far, which removes them from every repulsion sum.
    A robot that no longer moves needs no gradient, and its neighbours still see it
    through the pairs they share with it.
    """

    def __init__(self, model: CollisionModel, goals: np.ndarray, length_scale: float = 1.0):
        self.model = model
        self.targets = np.asarray(goals, dtype=float)
        arr = model.arrays
        self.lower = np.stack([arr.alpha_limits[:, 0], arr.beta_limits[:, 0]], axis=1)
        self.upper = np.stack([arr.alpha_limits[:, 1], arr.beta_limits[:, 1]], axis=1)
        self.pairs = model.rr_pairs
        n = model.n_robots
        bd = np.stack([np.arange(n), len(model.rf_pairs) + np.arange(n)], axis=1)
        self._has_bd = model.field_radius is not None
        self.obstacle_pairs = np.vstack([model.rf_pairs, bd]) if self._has_bd else model.rf_pairs
        self.scale = float(length_scale)
        self.set_live(np.ones(n, dtype=bool))

    def set_live(self, live: np.ndarray) -> None:
        """Evaluate only the pairs that involve a robot of boolean mask ``live`` (N,).

        The pair rows are recomputed only when the mask changes (robots stop rarely),
        so the same :class:`~astrobot_mnf.collision.pairs.PairSet` object is kept.
        """
        live = np.asarray(live, dtype=bool)
        old = getattr(self, "live", None)
        # called every step: a byte comparison is a fraction of np.array_equal's cost
        if old is not None and old.shape == live.shape and old.tobytes() == live.tobytes():
            return
        self.live = live.copy()
        self.live_pairs = live_pairs(self.model, self.live)

    def measure(self, q: np.ndarray, gradients: bool = True) -> Measurement:
        """Clearances (mm) of the live pairs at ``q``, with the rows they belong to."""
        ang = self.model.prepare(q)
        p = self.live_pairs
        return Measurement(p, pair_clearances(self.model, ang, p.rr, p.rf, p.bd, gradients))

    def to_distances(self, m: Measurement) -> SceneDistances:
        """Scaled clearances and gradients of every pair from a measurement.

        Pairs that were not measured (no live robot in them) read as far, which
        removes them from every repulsion sum.
        """
        c, p, s = m.values, m.pairs, self.scale
        P, F, n = len(self.model.rr_pairs), len(self.model.rf_pairs), self.n_agents
        pair = np.full(P, FAR)
        gi, gj = np.zeros((P, 2)), np.zeros((P, 2))
        pair[p.rr] = c.rr / s
        gi[p.rr], gj[p.rr] = c.rr_grad_i / s, c.rr_grad_j / s
        M = F + (n if self._has_bd else 0)
        obs, og = np.full(M, FAR), np.zeros((M, 2))
        obs[p.rf] = c.rf / s
        og[p.rf] = c.rf_grad / s
        if self._has_bd:
            obs[F + p.bd] = c.bd / s
            og[F + p.bd] = c.boundary_grad / s
        # offline robots never move: they are never live, so their own gradient rows
        # are never read; their neighbours see them through the shared pairs
        return SceneDistances(pair, gi, gj, obs, og)

    def distances(self, q: np.ndarray) -> SceneDistances:
        """Scaled clearances and gradients of every pair (non-live pairs read as far)."""
        return self.to_distances(self.measure(q))

    def probe(self, i: int, qi: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clearances of robot ``i`` at K trial configurations, all others frozen at ``q``.

        Vectorized over trials and robot i's pairs (see :meth:`Scene.probe`); the
        values are scaled by ``length_scale`` like :meth:`distances`.
        """
        m = self.model
        qi = np.atleast_2d(np.asarray(qi, dtype=float))
        k = len(qi)
        q = m.prepare(q)
        pi = np.flatnonzero((m.rr_pairs[:, 0] == i) | (m.rr_pairs[:, 1] == i))
        oi = np.flatnonzero(m.rf_pairs[:, 0] == i)
        # every (trial, pair) row: each side of the pair is robot i at the trial
        # angles or its neighbour at q, in the order rr_eval expects
        pair_rows = np.tile(pi, k)
        trial = np.repeat(qi, pi.size, axis=0)
        sides = []
        for col in (0, 1):
            robot = m.rr_pairs[pair_rows, col]
            is_i = (robot == i)[:, None]
            sides.append(m.geometry(robot, np.where(is_i, trial, q[robot])))
        c, _, _, d0, d1 = m.rr_eval(pair_rows, *sides, gradients=True)
        grr = np.where((m.rr_pairs[pair_rows, 0] == i)[:, None], d0, d1)
        gf = m.geometry(np.full(k * oi.size, i), np.repeat(qi, oi.size, axis=0))
        cf, _, gff = m.rf_eval(np.tile(oi, k), gf, gradients=True)
        parts_d = [c.reshape(k, pi.size), cf.reshape(k, oi.size)]
        parts_g = [grr.reshape(k, pi.size, 2), gff.reshape(k, oi.size, 2)]
        if self._has_bd:
            gb = m.geometry(np.full(k, i), qi)
            cb, gbd = m.boundary_eval(np.full(k, i), gb, gradients=True)
            parts_d.append(cb.reshape(k, 1))
            parts_g.append(gbd.reshape(k, 1, 2))
        s = self.scale
        return np.concatenate(parts_d, axis=1) / s, np.concatenate(parts_g, axis=1) / s

    def confinement_radius(self) -> np.ndarray:
        """Provable object-free joint-space radius around each goal (rad).

        With every robot at its goal, robot i's smallest clearance ``c_i`` (mm) to
        anything cannot close while its joints move by less than
        ``c_i / sqrt(R_alpha^2 + R_beta^2)``: a joint move ``(da, db)`` moves every
        capsule point by at most ``|da| R_alpha + |db| R_beta``, and Cauchy-Schwarz
        bounds that by ``|(da, db)| sqrt(R_alpha^2 + R_beta^2)``.
        """
        c = all_clearances(self.model, self.targets)
        n = self.n_agents
        cmin = np.full(n, np.inf)
        np.minimum.at(cmin, self.model.rr_pairs[:, 0], c.rr)
        np.minimum.at(cmin, self.model.rr_pairs[:, 1], c.rr)
        np.minimum.at(cmin, self.model.rf_pairs[:, 0], c.rf)
        if c.boundary is not None:
            cmin = np.minimum(cmin, c.boundary)
        lever = nm.hypot(self.model.reach_alpha, self.model.reach_beta)
        # an isolated robot: bound r by a full turn so omega stays meaningful
        r = np.minimum(cmin / lever, 2 * np.pi)
        # robots that do not move never use r; a goal that touches something (a fold
        # blocked by an offline robot) gets a vanishing region: the guard keeps the
        # robot off its goal and it is reported as failed
        r[~self.live] = 2 * np.pi
        return np.maximum(r, 1e-9)

    def collisions(self, q: np.ndarray) -> int:
        """Number of pairs in contact (clearance <= 0) at ``q``, over all pairs."""
        c = all_clearances(self.model, q)
        bd = 0 if c.boundary is None else int(np.count_nonzero(c.boundary <= 0))
        return int(np.count_nonzero(c.rr <= 0) + np.count_nonzero(c.rf <= 0)) + bd
