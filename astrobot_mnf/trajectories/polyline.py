"""Full-speed moves along a robot's own planned path, simplified in joint space.

A robot whose plan wiggles (the descent's small back-and-forth steps, a beta arm
that crawls while alpha waits) has a joint path much longer than its travel, and a
direct move (:mod:`.profiles`) leaves that path entirely, so its neighbours are often
in the way. In between lies the plan's path with the wiggles taken out: the
Ramer-Douglas-Peucker simplification of the robot's ``(alpha, beta)`` polyline in
joint space (:func:`path_corners`, tolerance in radians), driven at full speed
corner to corner (:func:`polyline_move`). A large tolerance gives the direct move
through the path's main corner (two segments via a plan sample), a small one keeps
close to the plan's geometry; every one is faster than the plan wherever the plan
crawls. :func:`polyline_candidates` lists them from the largest tolerance (the
fastest, furthest from the plan) to the smallest.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.validation import positive

#: Joint-space tolerances (deg) of the simplified paths, tried largest first.
TOLERANCES_DEG = (20.0, 10.0, 5.0, 2.5)


def path_corners(pts: np.ndarray, tol: float) -> np.ndarray:
    """Kept indices of the joint-space polyline ``pts`` (RDP, Euclidean in rad).

    Parameters
    ----------
    pts : ndarray, shape (n, 2)
        Joint angles along the path (rad).
    tol : float
        Largest distance of a dropped point from the simplified polyline (rad).

    Returns
    -------
    ndarray of int
        Sorted, first and last included.
    """
    positive("tol", tol, strict=False)
    n = len(pts)
    keep = np.zeros(n, dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, n - 1)]
    while stack:
        lo, hi = stack.pop()
        if hi - lo < 2:
            continue
        d = pts[hi] - pts[lo]
        q = pts[lo + 1 : hi] - pts[lo]
        dd = float(d[0] * d[0] + d[1] * d[1])
        s = np.clip((q[:, 0] * d[0] + q[:, 1] * d[1]) / dd, 0.0, 1.0) if dd > 0 else 0.0
        r = q - np.multiply.outer(s, d) if dd > 0 else q
        dev = np.sqrt(r[:, 0] * r[:, 0] + r[:, 1] * r[:, 1])
        k = int(np.argmax(dev))
        if dev[k] > tol:
            keep[lo + 1 + k] = True
            stack += [(lo, lo + 1 + k), (lo + 1 + k, hi)]
    return np.flatnonzero(keep)


def straight(p0: np.ndarray, p1: np.ndarray, step: float, independent: bool) -> np.ndarray:
    """Samples (excluding ``p0``, ending exactly at ``p1``) of a full-speed move.

    ``independent``: each joint moves ``step`` per sample until it arrives (both
    start together); otherwise the straight joint-space line, both joints arriving
    together at the speed of the longer one. Either takes ``ceil(max |p1 - p0| / step)``
    samples, so no joint moves more than ``step`` per sample.
    """
    d = p1 - p0
    n = max(int(np.ceil(np.abs(d).max() / step - 1e-9)), 1)
    k = np.arange(1, n + 1)[:, None]
    if independent:
        out = p0 + np.sign(d) * np.minimum(k * step, np.abs(d))
    else:
        out = p0 + d * (k / n)
    out[-1] = p1
    return out


def polyline_move(pts: np.ndarray, idx: np.ndarray, step: float, independent: bool) -> np.ndarray:
    """Samples (excluding ``pts[idx[0]]``, ending exactly at ``pts[idx[-1]]``) of a
    full-speed move through the corners ``pts[idx]``, each segment a
    :func:`straight` move (no joint moves more than ``step`` per sample)."""
    if len(idx) < 2:  # a path of one corner: nothing to move
        return np.zeros((0, pts.shape[1]))
    ends = zip(idx[:-1], idx[1:], strict=True)
    return np.concatenate([straight(pts[a], pts[b], step, independent) for a, b in ends])


def polyline_candidates(path: np.ndarray, step: float, finish: int) -> list[np.ndarray]:
    """Distinct simplified-path moves of ``path`` (samples 0 .. end, shape (n, 2)), each
    segment a joint-space line, that end before sample ``finish``; largest tolerance
    first."""
    out: list[np.ndarray] = []
    seen: set[tuple] = set()
    for tol in TOLERANCES_DEG:
        idx = path_corners(path, np.radians(tol))
        key = tuple(idx.tolist())
        if key in seen:
            continue
        seen.add(key)
        move = polyline_move(path, idx, step, False)
        if 0 < len(move) < finish:
            out.append(move)
    return out
