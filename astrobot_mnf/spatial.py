"""Fixed-radius neighbour search on a uniform grid, in numpy (linear in the points).

Focal-plane layouts are hexagonal grids: binning the points into square cells of the
search radius puts every neighbour in the same or an adjacent cell, so the candidate
pairs are the point pairs of adjacent cells, O(n) for a grid of bounded density. This
replaces a k-d tree on the run path (scipy.spatial costs more to import than a
500-robot field costs to plan).
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf import numerics as nm

#: Half of the 3 x 3 cell neighbourhood: each unordered cell pair once.
_HALF = ((0, 0), (1, 0), (-1, 1), (0, 1), (1, 1))
_FULL = tuple((dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1))


def close_pairs(points: np.ndarray, radius: float) -> np.ndarray:
    """Index pairs ``(i, j)``, ``i < j``, of points at most ``radius`` apart, sorted.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
    radius : float

    Returns
    -------
    ndarray of intp, shape (M, 2)
        Lexicographically sorted.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2 or not radius > 0:
        return np.zeros((0, 2), np.intp)
    i, j = _candidates(pts, pts, radius, _HALF, same=True)
    d2 = np.einsum("ij,ij->i", pts[i] - pts[j], pts[i] - pts[j])
    keep = d2 <= radius * radius
    pair = np.sort(np.stack([i[keep], j[keep]], axis=1), axis=1)
    return _sorted_unique(pair)


def cross_pairs(a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    """Index pairs ``(i, k)`` with ``|a[i] - b[k]| <= radius``, sorted.

    Parameters
    ----------
    a : ndarray, shape (N, 2)
    b : ndarray, shape (K, 2)
    radius : float

    Returns
    -------
    ndarray of intp, shape (M, 2)
    """
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    if not len(a) or not len(b) or not radius > 0:
        return np.zeros((0, 2), np.intp)
    i, k = _candidates(a, b, radius, _FULL, same=False)
    d2 = np.einsum("ij,ij->i", a[i] - b[k], a[i] - b[k])
    keep = d2 <= radius * radius
    return _sorted_unique(np.stack([i[keep], k[keep]], axis=1))


def nearest_distance(points: np.ndarray) -> np.ndarray:
    """Distance from each point to its nearest other point (inf for a lone point).

    Grows the search radius from the typical spacing until every point has a
    neighbour; on a grid this is one or two passes.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    out = np.full(n, np.inf)
    if n < 2:
        return out
    span = np.ptp(pts, axis=0).max()
    r = max(span / np.sqrt(n), 1e-9)
    while True:
        p = close_pairs(pts, r)
        if len(p):
            d = nm.hypot(*(pts[p[:, 0]] - pts[p[:, 1]]).T)
            np.minimum.at(out, p[:, 0], d)
            np.minimum.at(out, p[:, 1], d)
        if np.isfinite(out).all() or r > 2 * span + 1:
            return out
        r *= 2


def _sorted_unique(pair: np.ndarray) -> np.ndarray:
    """Rows of ``pair`` (non-negative ints) sorted lexicographically, duplicates dropped.

    Duplicates come only from coincident cells. One integer key per row instead of
    ``np.unique(axis=0)``, which imports numpy.ma (a tenth of numpy's import).
    """
    if not len(pair):
        return np.zeros((0, 2), np.intp)
    pair = pair.astype(np.int64)
    key = pair[:, 0] * (int(pair[:, 1].max()) + 1) + pair[:, 1]
    order = np.argsort(key, kind="stable")
    key = key[order]
    first = np.ones(len(key), dtype=bool)
    first[1:] = key[1:] != key[:-1]
    return pair[order[first]].astype(np.intp)


def _candidates(a, b, radius, offsets, same):
    """All (i in a, k in b) in adjacent cells of side ``radius``."""
    lo = np.minimum(a.min(axis=0), b.min(axis=0))
    ca = np.floor((a - lo) / radius).astype(np.int64)
    cb = np.floor((b - lo) / radius).astype(np.int64)
    width = int(max(ca[:, 0].max(), cb[:, 0].max())) + 3
    ka = (ca[:, 1] + 1) * width + ca[:, 0] + 1
    kb = (cb[:, 1] + 1) * width + cb[:, 0] + 1
    order = np.argsort(kb, kind="stable")
    keys, start, count = np.unique(kb[order], return_index=True, return_counts=True)
    ia_all, kb_all = [], []
    for dx, dy in offsets:
        want = ka + dy * width + dx  # the cell of b each point of a looks into
        pos = np.searchsorted(keys, want)
        pos_c = np.minimum(pos, len(keys) - 1)
        hit = keys[pos_c] == want
        src = np.flatnonzero(hit)
        cnt = count[pos_c[hit]]
        first = start[pos_c[hit]]
        rep = np.repeat(src, cnt)
        ramp = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        k = order[np.repeat(first, cnt) + ramp]
        if same and (dx, dy) == (0, 0):
            keep = rep < k
            rep, k = rep[keep], k[keep]
        elif same:
            keep = rep != k
            rep, k = rep[keep], k[keep]
        ia_all.append(rep)
        kb_all.append(k)
    return np.concatenate(ia_all), np.concatenate(kb_all)
