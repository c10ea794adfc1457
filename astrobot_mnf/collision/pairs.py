"""Clearances of a subset of a collision model's pairs (the per-step hot path).

The guard and the scene evaluate only the pairs that involve a moving robot;
robots that have stopped cost nothing.

:func:`pair_clearances` runs the compiled kernel (:mod:`astrobot_mnf.collision.compiled`)
when :func:`astrobot_mnf.kernels.compiled` says so, else :func:`numpy_pair_clearances`,
the reference it is tested against (the same values).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from astrobot_mnf import kernels
from astrobot_mnf.collision.clearance import Clearances
from astrobot_mnf.collision.kinds import kinds_of
from astrobot_mnf.collision.model import CollisionMasks, CollisionModel, Geometry


def _take(g: Geometry, idx: np.ndarray) -> Geometry:
    return Geometry(g.seg[idx], g.base[idx], g.elbow[idx])


def pair_clearances(
    model: CollisionModel,
    ang: np.ndarray,
    rr_idx: np.ndarray,
    rf_idx: np.ndarray,
    bd_idx: np.ndarray,
    gradients: bool = False,
) -> Clearances:
    """Clearances of robot-robot rows ``rr_idx``, robot-obstacle rows ``rf_idx`` and
    boundary robots ``bd_idx`` at angles ``ang`` (N, 2), already ``model.prepare``-d.

    Gradients are w.r.t. each robot's own ``(alpha, beta)`` and are not zeroed for
    offline robots. Runs the compiled kernel when :func:`astrobot_mnf.kernels.compiled`
    says so.
    """
    if kernels.compiled():
        from astrobot_mnf.collision.compiled import compiled_pair_clearances

        return compiled_pair_clearances(model, ang, rr_idx, rf_idx, bd_idx, gradients)
    return numpy_pair_clearances(model, ang, rr_idx, rf_idx, bd_idx, gradients)


def numpy_pair_clearances(
    model: CollisionModel,
    ang: np.ndarray,
    rr_idx: np.ndarray,
    rf_idx: np.ndarray,
    bd_idx: np.ndarray,
    gradients: bool = False,
) -> Clearances:
    """The numpy reference of :func:`pair_clearances` (same arguments and result)."""
    i, j = model.rr_pairs[rr_idx, 0], model.rr_pairs[rr_idx, 1]
    f = model.rf_pairs[rf_idx, 0]
    # geometry of the robots these pairs involve only
    need = np.zeros(model.n_robots, dtype=bool)
    for part in (i, j, f, bd_idx):
        need[part] = True
    idx = np.flatnonzero(need)
    pos = np.cumsum(need) - 1
    g = model.geometry(idx, ang[idx])
    rr, _, _, gi, gj = model.rr_eval(rr_idx, _take(g, pos[i]), _take(g, pos[j]), gradients)
    rf, _, gf = model.rf_eval(rf_idx, _take(g, pos[f]), gradients)
    bd, gb = (None, None)
    if model.field_radius is not None:
        bd, gb = model.boundary_eval(bd_idx, _take(g, pos[bd_idx]), gradients)
    return Clearances(rr, gi, gj, rf, gf, bd, gb)


def all_clearances(model: CollisionModel, angles: np.ndarray) -> Clearances:
    """Clearances (mm, no gradients) of every pair of the model at ``angles`` (N, 2).

    The same values as ``model.clearances(angles, gradients=False)`` (without the
    witnesses), through the compiled kernel when it is enabled.
    """
    rows = (np.arange(len(model.rr_pairs)), np.arange(len(model.rf_pairs)))
    return pair_clearances(model, model.prepare(angles), *rows, np.arange(model.n_robots))


def colliding(model: CollisionModel, angles: np.ndarray) -> CollisionMasks:
    """Masks of pairs (and robots vs the boundary) with clearance < 0 at ``angles``.

    The same values as ``model.clearances`` (see :func:`all_clearances`), through the
    compiled kernel when it runs.
    """
    c = all_clearances(model, angles)
    bd = c.boundary < 0 if c.boundary is not None else np.zeros(model.n_robots, bool)
    return CollisionMasks(c.rr < 0, c.rf < 0, bd)


def robots_in_collision(model: CollisionModel, angles: np.ndarray) -> np.ndarray:
    """Boolean ``(N,)``: the robot takes part in at least one collision at ``angles``."""
    c = all_clearances(model, angles)
    out = np.zeros(model.n_robots, dtype=bool)
    for kind in kinds_of(model):
        bad = kind.values(c) < 0
        ri, rj = kind.robots(model)
        out[ri[bad]] = True
        if rj is not None:
            out[rj[bad]] = True
    return out


class PairSet(NamedTuple):
    """Rows of the pairs evaluated at one step: robot-robot, robot-obstacle, boundary."""

    rr: np.ndarray
    rf: np.ndarray
    bd: np.ndarray


def live_pairs(model: CollisionModel, live: np.ndarray) -> PairSet:
    """The pairs that involve at least one robot of boolean mask ``live`` (N,)."""
    live = np.asarray(live, dtype=bool)
    return PairSet(
        # two column lookups: numpy's any(axis=1) over 2 columns is many times slower
        np.flatnonzero(live[model.rr_pairs[:, 0]] | live[model.rr_pairs[:, 1]]),
        np.flatnonzero(live[model.rf_pairs[:, 0]]),
        np.flatnonzero(live) if model.field_radius is not None else np.zeros(0, np.intp),
    )


class Measurement(NamedTuple):
    """Clearances (mm) of a :class:`PairSet` at one configuration."""

    pairs: PairSet
    values: Clearances


class ClearanceCache:
    """The latest measured clearance (mm) of every pair, as the guard reads them.

    The planner measures the live pairs each step (it needs their gradients for the
    potentials) and stores them here; the guard then knows the clearances at the
    current configuration without measuring again.
    """

    def __init__(self, model: CollisionModel):
        self.model = model
        self.rr = np.full(len(model.rr_pairs), np.inf)
        self.rf = np.full(len(model.rf_pairs), np.inf)
        self.bd = np.full(model.n_robots, np.inf)

    def update(self, m: Measurement) -> None:
        """Store the values of measurement ``m``."""
        self.rr[m.pairs.rr] = m.values.rr
        self.rf[m.pairs.rf] = m.values.rf
        if m.values.boundary is not None:
            self.bd[m.pairs.bd] = m.values.boundary

    def refresh(self, q: np.ndarray, live: np.ndarray | None = None) -> Measurement:
        """Measure the pairs of the ``live`` robots (default: all) at ``q`` and store them."""
        m = self.model
        pairs = live_pairs(m, np.ones(m.n_robots, bool) if live is None else live)
        meas = Measurement(pairs, pair_clearances(m, m.prepare(q), *pairs))
        self.update(meas)
        return meas

    def __call__(self, rr: np.ndarray, rf: np.ndarray, bd: np.ndarray):
        """Clearances ``(rr, rf, bd)`` of the given pair rows and boundary robots."""
        return self.rr[rr], self.rf[rf], self.bd[bd]
