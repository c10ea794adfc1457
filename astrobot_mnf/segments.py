"""Vectorized closest points between 2-D segments and from points to segments.

All functions take arrays whose leading dimensions broadcast together and whose
last dimension is 2 (x, y), and return the distance plus the witness points on
each segment. They solve the exact convex problem
``min_{s,t in [0,1]} |P(s) - Q(t)|`` (clamping the stationary point of the
quadratic, then re-projecting), so crossing segments give distance 0: a routine
that only measured endpoint-to-segment distances would miss that case.
"""

from __future__ import annotations

import numpy as np


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1]


def point_segment(
    p: np.ndarray, a0: np.ndarray, a1: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance from points to segments.

    Parameters
    ----------
    p : ndarray, shape (..., 2)
        Query points.
    a0, a1 : ndarray, shape (..., 2)
        Segment end points.

    Returns
    -------
    dist : ndarray, shape (...)
        Euclidean distance from ``p`` to the segment.
    t : ndarray, shape (...)
        Parameter in ``[0, 1]`` of the closest point ``a0 + t (a1 - a0)``.
    witness : ndarray, shape (..., 2)
        Closest point on the segment.
    """
    d = a1 - a0
    dd = _dot(d, d)
    # a zero-length segment is a point: t = 0 (guard the division, not the result)
    t = np.clip(_dot(p - a0, d) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    w = a0 + t[..., None] * d
    diff = p - w
    return np.sqrt(_dot(diff, diff)), t, w


def segment_segment(
    p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance between segments ``[p0, p1]`` and ``[q0, q1]`` with witness points.

    Parameters
    ----------
    p0, p1, q0, q1 : ndarray, shape (..., 2)
        End points; leading dimensions broadcast.

    Returns
    -------
    dist : ndarray, shape (...)
        Euclidean distance between the two segments (0 when they cross or touch).
    wp, wq : ndarray, shape (..., 2)
        Witness points on the first and second segment; ``|wq - wp| == dist``.

    Notes
    -----
    With ``P(s) = p0 + s d1`` and ``Q(t) = q0 + t d2`` the squared distance is a
    convex quadratic in ``(s, t)``. For non-parallel segments the unconstrained
    minimiser is clamped in ``s``, ``t`` is then the best parameter for that ``s``;
    if that ``t`` leaves ``[0, 1]`` it is clamped and ``s`` recomputed for it. This
    reaches the constrained minimum, but for nearly parallel segments the
    stationary point is ill-conditioned, so there (``sin^2`` of the angle below
    :data:`NEAR_PARALLEL`) the result is replaced by the best of the four
    endpoint-to-segment distances, which is exact whenever the minimum lies on an
    end point; an orientation test catches the remaining case, segments that cross.
    """
    p0, p1, q0, q1 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (p0, p1, q0, q1)))
    shape = p0.shape[:-1]
    p0, p1, q0, q1 = (v.reshape(-1, 2) for v in (p0, p1, q0, q1))
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    b = _dot(d1, d2)
    c = _dot(d1, r)
    f = _dot(d2, r)
    denom = a * e - b * b
    a_safe = np.where(a > 0, a, 1.0)
    e_safe = np.where(e > 0, e, 1.0)
    parallel = denom <= 0.0
    s = np.where(parallel, 0.0, np.clip((b * f - c * e) / np.where(parallel, 1.0, denom), 0.0, 1.0))
    t = (b * s + f) / e_safe
    # t outside [0, 1]: clamp it and take the best s for the clamped t
    s = np.where(
        t < 0.0,
        np.clip(-c / a_safe, 0.0, 1.0),
        np.where(t > 1.0, np.clip((b - c) / a_safe, 0.0, 1.0), s),
    )
    t = np.clip(t, 0.0, 1.0)
    s = np.where(a > 0, s, 0.0)
    t = np.where(e > 0, t, 0.0)
    wp = p0 + s[:, None] * d1
    wq = q0 + t[:, None] * d2
    diff = wq - wp
    dist = np.sqrt(_dot(diff, diff))
    near = np.flatnonzero(denom <= NEAR_PARALLEL * a * e)
    if near.size:
        _refine(near, p0, p1, q0, q1, dist, wp, wq)
    return dist.reshape(shape), wp.reshape(shape + (2,)), wq.reshape(shape + (2,))


#: ``sin^2`` of the angle between segments below which the end-point candidates
#: are used (the stationary point loses ~``eps / sin^2`` relative accuracy).
NEAR_PARALLEL = 1e-6


def _refine(k, p0, p1, q0, q1, dist, wp, wq):
    """Exact distance for nearly parallel rows ``k`` (updates the arrays in place)."""
    P0, P1, Q0, Q1 = p0[k], p1[k], q0[k], q1[k]
    cands = []
    for pt, s0, s1, on_p in (
        (P0, Q0, Q1, True),
        (P1, Q0, Q1, True),
        (Q0, P0, P1, False),
        (Q1, P0, P1, False),
    ):
        dd, _, w = point_segment(pt, s0, s1)
        cands.append((dd, (pt, w) if on_p else (w, pt)))
    best = np.argmin(np.stack([cd[0] for cd in cands]), axis=0)
    for m, (dd, (x, y)) in enumerate(cands):
        sel = best == m
        dist[k[sel]], wp[k[sel]], wq[k[sel]] = dd[sel], x[sel], y[sel]

    # a proper or touching crossing: each segment's ends lie on both sides of the other
    def orient(o, u, v):
        return (u[:, 0] - o[:, 0]) * (v[:, 1] - o[:, 1]) - (u[:, 1] - o[:, 1]) * (v[:, 0] - o[:, 0])

    cross = (orient(P0, P1, Q0) * orient(P0, P1, Q1) < 0) & (
        orient(Q0, Q1, P0) * orient(Q0, Q1, P1) < 0
    )
    if cross.any():
        kk = k[cross]
        # intersection point from the signed areas (well defined for a proper crossing)
        a0, a1 = orient(P0, P1, Q0)[cross], orient(P0, P1, Q1)[cross]
        x = Q0[cross] + (a0 / (a0 - a1))[:, None] * (Q1[cross] - Q0[cross])
        dist[kk], wp[kk], wq[kk] = 0.0, x, x
