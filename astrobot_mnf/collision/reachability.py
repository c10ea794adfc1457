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

from astrobot_mnf import numerics as nm
from astrobot_mnf.collision.cluster import ClusterSpace
from astrobot_mnf.collision.model import CollisionModel

#: Default lattice resolution of the certificate (deg per cell side).
RESOLUTION_DEG = 1.0
#: Cells per side of the groups a lattice is first measured by (see ``Lattice._hits``).
GROUP = 8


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


class Lattice:
    """The cells of one robot's joint box, blocked or not, and their components.

    Cells are measured in two levels. First groups of :data:`GROUP` by :data:`GROUP`
    cells: a group is *free* when every fixed row keeps a positive clearance over the
    whole group (its centre's clearance minus the motion bound of half the group).
    Free groups are an inner approximation of the free space (side-adjacent free groups
    are joined by a free straight move), so a target whose group is free and joined to
    the fold's free group by free groups is certainly not boxed in
    (:meth:`surely_reachable`). The cells of the other groups are measured only when
    asked (:attr:`labels`); a free group holds no blocked cell, so the result equals
    that of the full lattice.

    Parameters
    ----------
    model : CollisionModel
    robot : int
        Robot index.
    resolution_deg : float
        Largest cell side (deg).
    """

    def __init__(self, model: CollisionModel, robot: int, resolution_deg: float):
        arr = model.arrays
        self.space = ClusterSpace(model, arr.parked, np.array([robot]), static=True)
        self.fold = arr.parked[robot][None].astype(float)
        self.resolution_deg = float(resolution_deg)
        self.lo = np.array([arr.alpha_limits[robot, 0], arr.beta_limits[robot, 0]], float)
        self.hi = np.array([arr.alpha_limits[robot, 1], arr.beta_limits[robot, 1]], float)
        n = np.ceil((self.hi - self.lo) / np.radians(resolution_deg)).astype(int)
        self.n = np.maximum(1, n)
        self.w = (self.hi - self.lo) / self.n
        ng = -(-self.n // GROUP)  # groups per side
        self._g_lo = [np.arange(ng[k]) * GROUP for k in (0, 1)]
        self._g_hi = [np.minimum(self._g_lo[k] + GROUP, self.n[k]) for k in (0, 1)]
        ga, gb = (g.ravel() for g in np.meshgrid(*map(np.arange, ng), indexing="ij"))
        mid, half = (
            np.stack([f(k)[g] for k, g in ((0, ga), (1, gb))], -1)[:, None]
            for f in (
                lambda k: self.lo[k] + (self._g_lo[k] + self._g_hi[k]) / 2 * self.w[k],
                lambda k: (self._g_hi[k] - self._g_lo[k]) / 2 * self.w[k],
            )
        )
        sp = self.space
        free = np.all(sp.clearances(mid) - sp.bounds(half) > 0, axis=1).reshape(ng)
        self.group_free = free
        from scipy import ndimage  # here: a plan that needs no certificate never loads it

        self.group_labels, _ = ndimage.label(free)
        self._fine: tuple | None = None

    def _group_of(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = np.clip(((np.asarray(q, float) - self.lo) // self.w).astype(int), 0, self.n - 1)
        return k[:, 0] // GROUP, k[:, 1] // GROUP

    def surely_reachable(self, q: np.ndarray) -> np.ndarray:
        """Boolean (M,): a free path joins ``q`` (M, 2) to the fold (never boxed in)."""
        home = self.group_labels[self._group_of(self.fold)][0]
        return (self.group_labels[self._group_of(q)] == home) & (home > 0)

    def _measure(self) -> tuple:
        """The cells of the groups that are not free: hits (n_a, n_b, R), labels, home."""
        sp, w = self.space, self.w
        rows = len(sp.pairs.rr) + len(sp.pairs.rf) + len(sp.pairs.bd)
        hits = np.zeros((*self.n, rows), bool)
        cells = [
            np.stack(
                np.meshgrid(
                    np.arange(self._g_lo[0][a], self._g_hi[0][a]),
                    np.arange(self._g_lo[1][b], self._g_hi[1][b]),
                    indexing="ij",
                ),
                -1,
            ).reshape(-1, 2)
            for a, b in np.argwhere(~self.group_free)
        ]
        if cells:
            idx = np.concatenate(cells)
            c = sp.clearances((self.lo + (idx + 0.5) * w)[:, None])
            # blocked by a row: its clearance stays below zero all over the closed cell
            hits[idx[:, 0], idx[:, 1]] = c + sp.bounds((w / 2)[None, None])[0] < 0
        from scipy import ndimage

        labels, _ = ndimage.label(~hits.any(axis=2))  # 4-connectivity (default structure)
        k = self._cells(self.fold)
        return hits, labels, labels[k[0], k[1]][0]

    def _cells(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = np.clip(((np.asarray(q, float) - self.lo) // self.w).astype(int), 0, self.n - 1)
        return k[:, 0], k[:, 1]

    def _measured(self) -> tuple:
        if self._fine is None:
            self._fine = self._measure()
        return self._fine

    @property
    def hits(self) -> np.ndarray:
        """Per cell and fixed row (n_a, n_b, R): the row overlaps the arm all over it."""
        return self._measured()[0]

    @property
    def blocked(self) -> np.ndarray:
        """Per cell (n_a, n_b): some fixed row overlaps the arm all over it."""
        return self.hits.any(axis=2)

    @property
    def labels(self) -> np.ndarray:
        """4-connected component labels of the unblocked cells (0: blocked)."""
        return self._measured()[1]

    @property
    def home(self) -> int:
        """The label of the fold's cell."""
        return int(self._measured()[2])

    def label_of(self, q: np.ndarray) -> np.ndarray:
        """Component label (M,) of the cells holding joint angles ``q`` (M, 2)."""
        return self.labels[self._cells(q)]


def boxed_in(
    model: CollisionModel, robot: int, target: np.ndarray, resolution_deg: float = RESOLUTION_DEG
) -> BoxedIn | None:
    """The certificate that robot index ``robot`` cannot fold from ``target`` (rad), or None.

    ``None`` means *not proven*: a path to the fold free of fixed obstacles was found, or
    the lattice connects the target to the fold (a finer lattice may still prove it).
    """
    arr = model.arrays
    target = np.asarray(target, float)
    space = ClusterSpace(model, arr.parked, np.array([robot]), static=True)
    if not len(space.pairs.rr) + len(space.pairs.rf) + len(space.pairs.bd):
        return None
    if _single_joint_free(space, target, arr.parked[robot].astype(float)):
        return None
    lat = Lattice(model, robot, resolution_deg)
    pocket = lat.label_of(target[None])[0]
    if pocket == lat.home:
        return None
    rows = np.flatnonzero(lat.hits.any(axis=(0, 1)))
    return BoxedIn(
        robot=int(arr.ids[robot]),
        resolution_deg=lat.resolution_deg,
        alpha_deg=(float(np.degrees(lat.lo[0])), float(np.degrees(lat.hi[0]))),
        beta_deg=(float(np.degrees(lat.lo[1])), float(np.degrees(lat.hi[1]))),
        cells=int(lat.blocked.size),
        blocked=int(lat.blocked.sum()),
        pocket=int((lat.labels == pocket).sum()),
        obstacles=tuple(dict.fromkeys(lat.space.met(int(r)) for r in rows)),
    )


def boxed_in_mask(
    model: CollisionModel,
    robots: np.ndarray,
    angles: np.ndarray,
    resolution_deg: float = RESOLUTION_DEG,
) -> np.ndarray:
    """Boolean (M,): robot index ``robots[m]`` provably cannot fold from ``angles[m]``.

    The many-targets form of :func:`boxed_in` (the same lattice proof): one lattice per
    distinct robot near something fixed, each target a cell lookup.
    """
    robots = np.asarray(robots, dtype=np.intp)
    out = np.zeros(len(robots), bool)
    near = near_fixed(model)
    angles = np.asarray(angles, float)
    for r in np.unique(robots[near[robots]]):
        lat = Lattice(model, int(r), resolution_deg)
        rows = np.flatnonzero(robots == r)
        rows = rows[~lat.surely_reachable(angles[rows])]
        if rows.size:
            out[rows] = lat.label_of(angles[rows]) != lat.home
    return out
