"""The result of every clearance evaluation: :class:`Clearances`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Clearances:
    """Clearances of a set of pairs at one configuration, with gradients and witnesses.

    Every evaluation returns this type: all neighbour pairs of a model
    (``CollisionModel.clearances``, the FCL backend; witnesses filled) or the rows a
    planning step measures (``pairs.pair_clearances``; witnesses ``None``, gradients
    ``None`` when not asked for). Clearance is the distance between the capsule axes
    (a robot's and another robot's or an obstacle's) minus both radii, in mm:
    positive means free space, zero contact, negative penetration. Gradients are in
    mm/rad, columns ``(d/dalpha, d/dbeta)`` of the robot named by the field; offline
    robots get zero rows in the whole-model form.

    Attributes
    ----------
    rr : ndarray, shape (P,)
        Robot-robot clearance of each pair row (the minimum over its capsule pairs).
    rr_grad_i, rr_grad_j : ndarray, shape (P, 2), or None
        ``d rr / d (alpha, beta)`` of robot ``i`` resp. robot ``j``.
    rf : ndarray, shape (F,)
        Robot-obstacle clearance of each ``CollisionModel.rf_pairs`` row.
    rf_grad : ndarray, shape (F, 2), or None
        ``d rf / d (alpha, beta)`` of the robot.
    boundary : ndarray, shape (B,) or None
        ``field_radius`` minus the farthest capsule extent of each robot; ``None``
        when the layout has no field radius.
    boundary_grad : ndarray, shape (B, 2) or None
        Its gradient.
    rr_witness_i, rr_witness_j : ndarray, shape (P, 2), or None
        Witness points on the capsule axes of robot ``i`` resp. ``j``.
    rf_witness : ndarray, shape (F, 2), or None
        Witness point on the robot's capsule axis.
    """

    rr: np.ndarray
    rr_grad_i: np.ndarray | None
    rr_grad_j: np.ndarray | None
    rf: np.ndarray
    rf_grad: np.ndarray | None
    boundary: np.ndarray | None = None
    boundary_grad: np.ndarray | None = None
    rr_witness_i: np.ndarray | None = None
    rr_witness_j: np.ndarray | None = None
    rf_witness: np.ndarray | None = None

    def min_clearance(self) -> float:
        """Smallest clearance of any pair or robot-boundary (``inf`` if there is none)."""
        parts = [self.rr, self.rf] + ([self.boundary] if self.boundary is not None else [])
        vals = [float(p.min()) for p in parts if p.size]
        return min(vals) if vals else float("inf")
