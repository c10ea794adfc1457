"""Clearances of a subset of a collision model's pairs (the per-step hot path).

The guard and the scene evaluate only the pairs that involve a moving robot;
robots that have stopped cost nothing.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.model import Geometry


class PairClearances(NamedTuple):
    """Clearances (mm) of selected pairs; gradient fields are None without gradients."""

    rr: np.ndarray
    rr_grad_i: np.ndarray | None
    rr_grad_j: np.ndarray | None
    rf: np.ndarray
    rf_grad: np.ndarray | None
    bd: np.ndarray | None
    bd_grad: np.ndarray | None


def _take(g: Geometry, idx: np.ndarray) -> Geometry:
    return Geometry(g.seg[idx], g.base[idx], g.elbow[idx])


def pair_clearances(
    model: CollisionModel,
    ang: np.ndarray,
    rr_idx: np.ndarray,
    rf_idx: np.ndarray,
    bd_idx: np.ndarray,
    gradients: bool = False,
) -> PairClearances:
    """Clearances of robot-robot rows ``rr_idx``, robot-fiducial rows ``rf_idx`` and
    boundary robots ``bd_idx`` at angles ``ang`` (N, 2), already ``model.prepare``-d."""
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
    return PairClearances(rr, gi, gj, rf, gf, bd, gb)
