"""Reachable (robot, target, fiber, elbow branch) candidates of a catalog.

A k-d tree over the catalog answers, for every online robot and fiber, which
targets lie within the outer patrol radius; inverse kinematics (both elbow
branches) then keeps the ones the joint limits allow and that lie outside the robot's
forbidden joint regions. The work is linear in the
catalog size: each target is examined by the few robots whose patrol discs hold
it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from astrobot_mnf import kinematics as kin
from astrobot_mnf import numerics as nm
from astrobot_mnf.assignment.catalog import Catalog
from astrobot_mnf.assignment.fibers import DEFAULT_FIBER, FiberSet, layout_fibers

#: Two branches closer than this (rad, both joints) are the same configuration.
SAME_BRANCH_RAD = 1e-9


@dataclass(frozen=True)
class Candidates:
    """Every way a robot can put one of its fibers on a catalog target.

    Rows are sorted by robot index, then target row, fiber and branch.

    Attributes
    ----------
    robot : ndarray of int, shape (C,)
        Robot index (position in ``layout.robots``).
    target : ndarray of int, shape (C,)
        Catalog row.
    fiber : ndarray of int, shape (C,)
        Index into ``fibers.names``.
    branch : ndarray of int, shape (C,)
        Elbow branch (0 or 1, see :func:`~astrobot_mnf.kinematics.inverse_branches`).
    angles : ndarray, shape (C, 2)
        ``(alpha, beta)`` (rad) that put the fiber on the target.
    weight : ndarray, shape (C,)
        The target's weight.
    fibers : FiberSet
        The fibers the indices refer to.
    """

    robot: np.ndarray
    target: np.ndarray
    fiber: np.ndarray
    branch: np.ndarray
    angles: np.ndarray
    weight: np.ndarray
    fibers: FiberSet

    def __len__(self) -> int:
        return len(self.robot)


def fiber_codes(catalog: Catalog, fibers: FiberSet) -> np.ndarray:
    """Per catalog row: the required fiber index, or -1 for any science fiber.

    Raises
    ------
    CatalogError
        A row names a fiber the layout does not know, or one that is not a science
        fiber (the metrology fiber); the message names the file and the line.
    """
    codes = np.full(len(catalog), -1, dtype=np.intp)
    named = catalog.fiber != DEFAULT_FIBER
    if not named.any():
        return codes
    index = {name: k for k, name in enumerate(fibers.names) if name != DEFAULT_FIBER}
    science = ", ".join(n for n in sorted(index) if fibers.science[index[n]])
    for k in np.flatnonzero(named):
        name = str(catalog.fiber[k])
        if name not in index:
            known = science or "none: the layout defines no named fibers"
            raise catalog.error(int(k), f"fiber: unknown fiber {name!r} (science fibers: {known})")
        if not fibers.science[index[name]]:
            raise catalog.error(
                int(k), f"fiber: {name!r} is not a science fiber (science fibers: {science})"
            )
        codes[k] = index[name]
    return codes


def _within_reach(tree, base: np.ndarray, radius: np.ndarray, robots: np.ndarray):
    """(robot, target) index pairs with the target within ``radius`` of the robot base."""
    hits = tree.query_ball_point(base[robots], radius[robots], return_sorted=False)
    counts = np.fromiter(map(len, hits), dtype=np.intp, count=len(hits))
    targets = np.fromiter(itertools.chain.from_iterable(hits), dtype=np.intp, count=counts.sum())
    return np.repeat(robots, counts), targets


def find_candidates(model, catalog: Catalog, fibers: FiberSet | None = None) -> Candidates:
    """All candidates of ``catalog`` on the online robots of ``model``'s layout.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout (only its layout arrays are used here).
    catalog : Catalog
        The targets.
    fibers : FiberSet, optional
        Defaults to :func:`~astrobot_mnf.assignment.fibers.layout_fibers`.

    Returns
    -------
    Candidates
    """
    from scipy.spatial import cKDTree  # lazily: the CLI imports this module for --help

    arr = model.arrays
    fibers = fibers if fibers is not None else layout_fibers(model.layout)
    want = fiber_codes(catalog, fibers)
    online = np.flatnonzero(~arr.offline)
    parts = []
    if len(catalog) and online.size:
        tree = cKDTree(catalog.xy)
        for f in np.flatnonzero(fibers.science).tolist():  # never a non-science fiber
            off = fibers.offsets[f]
            outer = arr.alpha_len + nm.hypot(off[:, 0], off[:, 1]) + 1e-9
            carriers = online[np.isfinite(outer[online])]
            if not carriers.size:
                continue
            rob, tgt = _within_reach(tree, arr.base, outer, carriers)
            keep = (want[tgt] == -1) | (want[tgt] == f)
            parts.append((rob[keep], tgt[keep], np.full(int(keep.sum()), f, dtype=np.intp)))
    if not parts:
        empty = np.zeros(0, dtype=np.intp)
        parts = [(empty, empty, empty)]
    rob, tgt, fib = (np.concatenate(p) for p in zip(*parts, strict=True))
    offsets = fibers.offsets[fib, rob]
    ang, reach, fits = kin.inverse_branches(arr, catalog.xy[tgt], offsets, robots=rob)
    ok = reach[:, None] & fits
    regions = model.layout.joint_regions
    if len(regions):  # never a configuration inside a forbidden joint region
        for b in range(ang.shape[1]):
            ok[:, b] &= ~regions.inside_rows(rob, ang[:, b])
    # the second branch duplicates the first at the annulus edges (beta' = 0 or pi)
    same = np.all(np.abs(ang[:, 0] - ang[:, 1]) < SAME_BRANCH_RAD, axis=1)
    ok[:, 1] &= ~(same & ok[:, 0])
    row, branch = np.nonzero(ok)
    order = np.lexsort((branch, fib[row], tgt[row], rob[row]))
    row, branch = row[order], branch[order]
    return Candidates(
        robot=rob[row],
        target=tgt[row],
        fiber=fib[row],
        branch=branch.astype(np.intp),
        angles=ang[row, branch],
        weight=catalog.weight[tgt[row]],
        fibers=fibers,
    )
