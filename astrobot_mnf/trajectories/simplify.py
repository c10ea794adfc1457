"""Ramer-Douglas-Peucker simplification of per-joint motion in (time, angle).

Each joint of each robot is a piecewise-linear function of time through the
samples of the (shortened) field. :func:`rdp` keeps a subset of those samples,
always the first and the last, such that the piecewise-linear function through the
kept samples differs from the original by at most ``tol`` **at every time** (the
deviation is measured along the angle axis, at equal times, not perpendicular to
the chord: what matters is where the joint is at a given time).

The kept samples keep their times and angles exactly, and a chord's slope is the
mean slope of the samples it replaces, so a simplified joint is never faster than
the original (the speed limit carries over).
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.errors import InputError
from astrobot_mnf.validation import positive

#: Default joint-angle tolerance of the simplification (deg).
TOLERANCE_DEG = 0.1


def _corners(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the samples where the slope changes (ends included)."""
    slope = np.diff(y) / np.diff(t)
    bend = np.abs(np.diff(slope)) > 1e-12 * (1.0 + np.abs(slope[1:]))
    return np.r_[0, np.flatnonzero(bend) + 1, len(y) - 1]


def rdp(t, y, tol: float) -> np.ndarray:
    """Kept sample indices of ``y(t)`` within ``tol`` (sorted; first and last included).

    Parameters
    ----------
    t : array_like, shape (K,)
        Strictly increasing times.
    y : array_like, shape (K,)
        Values at those times.
    tol : float
        Largest allowed deviation ``|y_simplified(t) - y(t)|`` at any time, >= 0.
        With ``tol = 0`` only the samples where the slope changes are kept.

    Returns
    -------
    ndarray of int
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    positive("tol", tol, strict=False)
    if t.ndim != 1 or t.shape != y.shape or len(t) == 0:
        raise InputError(f"rdp: t and y must be 1-d of one length, got {t.shape}, {y.shape}")
    if len(t) < 3:
        return np.arange(len(t))
    if not (np.diff(t) > 0).all():
        raise InputError("rdp: times must be strictly increasing")
    idx = _corners(t, y)  # only corners can be farthest from a chord
    tc, yc = t[idx], y[idx]
    keep = np.zeros(len(idx), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(idx) - 1)]
    while stack:
        lo, hi = stack.pop()
        if hi - lo < 2:
            continue
        s = (tc[lo + 1 : hi] - tc[lo]) / (tc[hi] - tc[lo])
        dev = np.abs(yc[lo + 1 : hi] - (yc[lo] + s * (yc[hi] - yc[lo])))
        k = int(np.argmax(dev))
        if dev[k] > tol:
            mid = lo + 1 + k
            keep[mid] = True
            stack.append((lo, mid))
            stack.append((mid, hi))
    return idx[keep]


def simplify_field(times, traj, tol) -> list[list[np.ndarray]]:
    """Kept sample indices of every joint of every robot.

    Parameters
    ----------
    times : array_like, shape (K,)
        Sample times (s), strictly increasing.
    traj : array_like, shape (K, N, 2)
        Joint angles (rad).
    tol : float or array_like, shape (N,)
        Tolerance (rad), one for all robots or one per robot.

    Returns
    -------
    list of [alpha_indices, beta_indices] per robot
    """
    traj = np.asarray(traj, dtype=float)
    tol = np.broadcast_to(np.asarray(tol, dtype=float), (traj.shape[1],))
    return [[rdp(times, traj[:, i, j], float(tol[i])) for j in (0, 1)] for i in range(len(tol))]
