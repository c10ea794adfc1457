"""The guard's fast path: which pairs could come within the margin during a step.

A pair whose clearance ``c0`` exceeds the motion bound of both its robots' proposed
moves by more than the margin cannot violate the guard's test for the move or any
of its fallbacks (see ``guard.py``). Most steps of a field have no other pair at all,
and then the proposed moves are accepted without evaluating anything.

:func:`near_pairs` is the numpy reference; the compiled guard
(:mod:`astrobot_mnf.coordination.guard_compiled`) makes the same selection in its first pass.
"""

from __future__ import annotations

import numpy as np


def near_pairs(model, moving, step, reach, cache, margin):
    """Rows of the robot-robot and robot-obstacle pairs, and the boundary robots, near enough
    to need checking.

    Parameters
    ----------
    model : CollisionModel
    moving : ndarray of bool, shape (N,)
    step : ndarray, shape (N, 2)
        Proposed joint moves (rad).
    reach : ndarray, shape (N, 2)
        Lever arms of the alpha and beta joints (mm).
    cache : callable
        ``cache(rr, rf, bd)`` -> clearances at the current configuration of those
        pairs (a :class:`~astrobot_mnf.collision.pairs.ClearanceCache`; the compiled
        version reads its arrays directly).
    margin : float
        The guard's margin (mm).

    Returns
    -------
    rr, rf : ndarray of int
    bd : ndarray of bool, shape (N,)
    """
    n = model.n_robots
    rr_all = np.flatnonzero(moving[model.rr_pairs].any(axis=1))
    rf_all = np.flatnonzero(moving[model.rf_pairs[:, 0]])
    b_max = (np.abs(step) * reach).sum(axis=1)
    c0_rr, c0_rf, c0_bd = cache(rr_all, rf_all, np.arange(n))
    i0, j0 = model.rr_pairs[rr_all, 0], model.rr_pairs[rr_all, 1]
    rr = rr_all[c0_rr - b_max[i0] - b_max[j0] <= margin]
    rf = rf_all[c0_rf - b_max[model.rf_pairs[rf_all, 0]] <= margin]
    bd = (c0_bd - b_max <= margin) if model.field_radius is not None else np.zeros(n, bool)
    return rr, rf, bd
