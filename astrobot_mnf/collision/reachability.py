"""Certificates that a robot's target is boxed in: no path to the fold, whatever the others do.

A robot whose arm, at its target, sits in a pocket of fixed obstacles (fiducials, GFAs,
offline robots, the field boundary) can never fold, and so can never reach that target
from the fold, for any motion of its neighbours: the neighbours can move away, the
fixed obstacles cannot. :func:`boxed_in` proves it on a lattice of the robot's own
joint space:

- the joint box (the robot's joint limits) is cut into cells of ``resolution_deg``;
- a cell is **blocked** when some fixed obstacle overlaps the arm at *every* angle pair
  of the closed cell: its clearance at the cell centre plus the motion bound of half a
  cell (``h_alpha R_alpha + h_beta R_beta``, the bound ``verify`` uses) is below zero;
- a collision-free joint path from the target to the fold would pass through a chain of
  side-adjacent cells each holding a free point, none of them blocked; so if the
  target's cell and the fold's cell lie in different 4-connected components of the
  unblocked cells, no such path exists.

The proof is sound at any resolution (blocked cells are blocked everywhere); a coarser
lattice proves fewer targets boxed in, never a reachable one. The robot's own straight
and single-joint moves to the fold are tried first: if one is free of fixed obstacles
the target is not boxed in and no lattice is built.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from astrobot_mnf import numerics as nm
from astrobot_mnf.collision.cluster import ClusterSpace
from astrobot_mnf.collision.model import CollisionModel

#: Default lattice resolution of the certificate (deg per cell side).
RESOLUTION_DEG = 1.0


@dataclass(frozen=True)
class BoxedIn:
    """The evidence that a target cannot be folded from (so cannot be reached).

    Attributes
    ----------
    robot : int
        Robot id.
    resolution_deg : float
        Cell side of the lattice (deg; alpha and beta cells divide the limits evenly,
        so they are at most this).
    alpha_deg, beta_deg : tuple of float
        The region searched: the robot's whole joint box (deg).
    cells, blocked, pocket : int
        Cells of the lattice, cells proven blocked, and cells reachable from the target
        (the pocket it is confined to).
    obstacles : tuple of str
        The fixed obstacles that block cells (``"fiducial 3"``, ``"boundary"``, ...).
    """

    robot: int
    resolution_deg: float
    alpha_deg: tuple[float, float]
    beta_deg: tuple[float, float]
    cells: int
    blocked: int
    pocket: int
    obstacles: tuple[str, ...]

    def to_dict(self) -> dict:
        """JSON-ready form (the ``certificate`` of an ``unreachable`` robot)."""
        return {
            "kind": "boxed-in",
            "robot": self.robot,
            "resolution_deg": self.resolution_deg,
            "alpha_deg": list(self.alpha_deg),
            "beta_deg": list(self.beta_deg),
            "cells": self.cells,
            "blocked": self.blocked,
            "pocket": self.pocket,
            "obstacles": list(self.obstacles),
        }

    def describe(self) -> str:
        """One line for messages and reports."""
        return (
            f"boxed in by {', '.join(self.obstacles)}: no path to the fold at "
            f"{self.resolution_deg:g} deg ({self.pocket} of {self.cells} cells reachable)"
        )


def near_fixed(model: CollisionModel) -> np.ndarray:
    """Boolean ``(N,)``: the online robot can touch something fixed (an obstacle, an
    offline robot, the boundary); only these can be boxed in."""
    out = np.zeros(model.n_robots, bool)
    out[model.rf_pairs[:, 0]] = True
    rr = model.rr_pairs
    off = ~model.online
    out[rr[off[rr[:, 1]], 0]] = True
    out[rr[off[rr[:, 0]], 1]] = True
    if model.field_radius is not None:
        b = model.arrays.base
        out |= nm.hypot(b[:, 0], b[:, 1]) + model.reach_alpha >= model.field_radius
    return out & model.online


def _single_joint_free(space: ClusterSpace, target: np.ndarray, fold: np.ndarray) -> bool:
    corners = (np.array([[target[0], fold[1]]]), np.array([[fold[0], target[1]]]))
    t, f = target[None], fold[None]
    if space.edge_free(t, f):
        return True
    return any(space.edge_free(t, c) and space.edge_free(c, f) for c in corners)


def boxed_in(
    model: CollisionModel, robot: int, target: np.ndarray, resolution_deg: float = RESOLUTION_DEG
) -> BoxedIn | None:
    """The certificate that robot index ``robot`` cannot fold from ``target`` (rad), or None.

    ``None`` means *not proven*: a path to the fold free of fixed obstacles was found, or
    the lattice connects the target to the fold (a finer lattice may still prove it).
    """
    arr = model.arrays
    fold = arr.parked[robot].astype(float)
    target = np.asarray(target, float)
    space = ClusterSpace(model, arr.parked, np.array([robot]), static=True)
    if not len(space.pairs.rr) + len(space.pairs.rf) + len(space.pairs.bd):
        return None
    if _single_joint_free(space, target, fold):
        return None
    lo = np.array([arr.alpha_limits[robot, 0], arr.beta_limits[robot, 0]])
    hi = np.array([arr.alpha_limits[robot, 1], arr.beta_limits[robot, 1]])
    n = np.maximum(1, np.ceil((hi - lo) / np.radians(resolution_deg)).astype(int))
    w = (hi - lo) / n
    ca = lo[0] + (np.arange(n[0]) + 0.5) * w[0]
    cb = lo[1] + (np.arange(n[1]) + 0.5) * w[1]
    centres = np.stack(np.meshgrid(ca, cb, indexing="ij"), axis=-1).reshape(-1, 1, 2)
    c = space.clearances(centres)
    hits = c + space.bounds((w / 2)[None, None])[0] < 0  # blocked at every point of the cell
    blocked = hits.any(axis=1).reshape(n)
    labels, _ = ndimage.label(~blocked)  # 4-connectivity (the default structure)

    def cell(q):
        return tuple(np.clip(((q - lo) // w).astype(int), 0, n - 1))

    home, pocket = labels[cell(fold)], labels[cell(target)]
    if home == pocket:
        return None
    rows = np.flatnonzero(hits.any(axis=0))
    return BoxedIn(
        robot=int(arr.ids[robot]),
        resolution_deg=float(resolution_deg),
        alpha_deg=(float(np.degrees(lo[0])), float(np.degrees(hi[0]))),
        beta_deg=(float(np.degrees(lo[1])), float(np.degrees(hi[1]))),
        cells=int(blocked.size),
        blocked=int(blocked.sum()),
        pocket=int((labels == pocket).sum()),
        obstacles=tuple(dict.fromkeys(space.met(int(r)) for r in rows)),
    )
