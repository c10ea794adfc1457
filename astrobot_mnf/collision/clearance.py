"""The results of clearance evaluations: :class:`Clearances` (every pair, with witnesses)
and :class:`PairClearances` (a subset of pairs, the per-step form)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


@dataclass(frozen=True)
class Clearances:
    """Clearances of all neighbour pairs of one configuration, with gradients.

    Clearance is the distance between the capsule axes (a robot's and another
    robot's or an obstacle's) minus both radii, in mm: positive means free space, zero contact,
    negative penetration. Gradients are in mm/rad, columns ``(d/dalpha, d/dbeta)``
    of the robot named by the field; offline robots get zero rows.

    Attributes
    ----------
    rr : ndarray, shape (P,)
        Robot-robot clearance of each ``CollisionModel.rr_pairs`` row (the minimum
        over its capsule pairs).
    rr_witness_i, rr_witness_j : ndarray, shape (P, 2)
        Witness points on the capsule axes of robot ``i`` resp. ``j``.
    rr_grad_i, rr_grad_j : ndarray, shape (P, 2)
        ``d rr / d (alpha, beta)`` of robot ``i`` resp. robot ``j``.
    rf : ndarray, shape (F,)
        Robot-obstacle clearance of each ``CollisionModel.rf_pairs`` row.
    rf_witness : ndarray, shape (F, 2)
        Witness point on the robot's capsule axis.
    rf_grad : ndarray, shape (F, 2)
        ``d rf / d (alpha, beta)`` of the robot.
    boundary : ndarray, shape (N,) or None
        ``field_radius`` minus the farthest capsule extent of each robot; ``None``
        when the layout has no field radius.
    boundary_grad : ndarray, shape (N, 2) or None
        Its gradient, or ``None``.
    """

    rr: np.ndarray
    rr_witness_i: np.ndarray
    rr_witness_j: np.ndarray
    rr_grad_i: np.ndarray
    rr_grad_j: np.ndarray
    rf: np.ndarray
    rf_witness: np.ndarray
    rf_grad: np.ndarray
    boundary: np.ndarray | None = None
    boundary_grad: np.ndarray | None = None

    def min_clearance(self) -> float:
        """Smallest clearance of any pair or robot-boundary (``inf`` if there is none)."""
        parts = [self.rr, self.rf] + ([self.boundary] if self.boundary is not None else [])
        vals = [float(p.min()) for p in parts if p.size]
        return min(vals) if vals else float("inf")


class PairClearances(NamedTuple):
    """Clearances (mm) of selected pairs; gradient fields are None without gradients."""

    rr: np.ndarray
    rr_grad_i: np.ndarray | None
    rr_grad_j: np.ndarray | None
    rf: np.ndarray
    rf_grad: np.ndarray | None
    bd: np.ndarray | None
    bd_grad: np.ndarray | None
