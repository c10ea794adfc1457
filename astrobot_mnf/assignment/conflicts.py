"""Collisions of candidate configurations: with fixed obstacles, folds and each other.

Three kinds of contact, all evaluated with the layout's
:class:`~astrobot_mnf.collision.CollisionModel` capsules, vectorised over rows:

- **static blocks**: the robot at the candidate touches a fixed obstacle, an offline
  robot (standing at its parked angles) or the field boundary. Such a candidate
  can never be used.
- **fold hits**: the robot at the candidate touches an online neighbour standing
  at its fold. Robots without a target wait folded, so the candidate may only be
  used when that neighbour gets a target too.
- **conflicts**: two candidates of different robots touch each other; at most one
  of them may be chosen.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.collision.model import Geometry
from astrobot_mnf.errors import InputError

#: Rows per vectorised clearance evaluation (bounds the temporary arrays).
CHUNK = 400_000
#: The most candidate pairs of neighbouring robots one assignment tests (their indices
#: take 24 bytes a pair; the geometry is made a chunk at a time). A random catalog of
#: 3,000 targets on the SDSS-V wok gives some 10^5.
MAX_NEAR_PAIRS = 30_000_000

BLOCK_OBSTACLE, BLOCK_OFFLINE, BLOCK_BOUNDARY = "obstacle", "offline_robot", "boundary"


def take(g: Geometry, rows: np.ndarray) -> Geometry:
    """Rows ``rows`` of a geometry."""
    return Geometry(g.seg[rows], g.base[rows], g.elbow[rows])


def _expand(owner: np.ndarray, indptr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cross every row with the CSR entries of its owner: ``(row index, entry index)``."""
    start = indptr[owner]
    count = indptr[owner + 1] - start
    rows = np.repeat(np.arange(len(owner)), count)
    first = np.repeat(start - (np.cumsum(count) - count), count)
    return rows, first + np.arange(int(count.sum()))


def _csr(keys: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Stable order of ``keys`` and the CSR pointer of ``n`` groups."""
    order = np.argsort(keys, kind="stable")
    indptr = np.zeros(n + 1, dtype=np.intp)
    np.cumsum(np.bincount(keys, minlength=n), out=indptr[1:])
    return order, indptr


def _chunks(n: int):
    for s in range(0, n, CHUNK):
        yield slice(s, min(n, s + CHUNK))


def _rr_clearance(model, pair_rows, g_first: Geometry, g_second: Geometry) -> np.ndarray:
    out = np.empty(len(pair_rows))
    for sl in _chunks(len(pair_rows)):
        c, *_ = model.rr_eval(pair_rows[sl], take(g_first, sl), take(g_second, sl), gradients=False)
        out[sl] = c
    return out


def static_blocks(model, robot: np.ndarray, g: Geometry, margin: float):
    """Blocks and fold hits of candidates on robots ``robot`` with geometry ``g``.

    Returns
    -------
    reason : ndarray of object, shape (C,)
        ``""`` for a usable candidate, else ``"obstacle"``, ``"offline_robot"`` or
        ``"boundary"`` (the first that applies, in that order).
    fold_hits : ndarray of int, shape (H, 2)
        ``(candidate, robot index)``: the candidate touches that online robot's fold.
    """
    n_c = len(robot)
    reason = np.full(n_c, "", dtype=object)
    # fixed obstacles: rf_pairs are sorted by robot
    rf = model.rf_pairs
    if len(rf) and n_c:
        indptr = np.searchsorted(rf[:, 0], np.arange(model.n_robots + 1))
        cand, rows = _expand(robot, indptr)
        c = np.empty(len(rows))
        for sl in _chunks(len(rows)):
            c[sl] = model.rf_eval(rows[sl], take(g, cand[sl]), gradients=False)[0]
        reason[np.unique(cand[c < margin])] = BLOCK_OBSTACLE
    # neighbours standing still: offline robots at their parked angles, the others folded
    rr = model.rr_pairs
    fold_hits = np.zeros((0, 2), dtype=np.intp)
    if len(rr) and n_c:
        owner = np.concatenate([rr[:, 0], rr[:, 1]])
        other = np.concatenate([rr[:, 1], rr[:, 0]])
        first = np.concatenate([np.ones(len(rr), bool), np.zeros(len(rr), bool)])
        prow = np.concatenate([np.arange(len(rr)), np.arange(len(rr))])
        order, indptr = _csr(owner, model.n_robots)
        cand, ent = _expand(robot, indptr)
        ent = order[ent]
        allr = np.arange(model.n_robots)
        parked = model.geometry(allr, model.arrays.parked)
        gc, go = take(g, cand), take(parked, other[ent])
        f = first[ent][:, None, None, None]
        g_i = Geometry(np.where(f, gc.seg, go.seg), *_pick(f, gc, go))
        g_j = Geometry(np.where(f, go.seg, gc.seg), *_pick(f, go, gc))
        hit = _rr_clearance(model, prow[ent], g_i, g_j) < margin
        off = model.arrays.offline[other[ent]]
        blocked = np.unique(cand[hit & off])
        reason[blocked[reason[blocked] == ""]] = BLOCK_OFFLINE
        fold_hits = np.unique(np.stack([cand[hit & ~off], other[ent][hit & ~off]], 1), axis=0)
    bd, _ = model.boundary_eval(robot, g, gradients=False)
    if bd is not None:
        out = (bd < margin) & (reason == "")
        reason[out] = BLOCK_BOUNDARY
    return reason, fold_hits.reshape(-1, 2).astype(np.intp)


def _pick(f, ga: Geometry, gb: Geometry):
    """(base, elbow) of ``ga`` where ``f`` else of ``gb``."""
    f2 = f[:, :, 0, 0]
    return np.where(f2, ga.base, gb.base), np.where(f2, ga.elbow, gb.elbow)


def _bounding_circles(model, robot: np.ndarray, g: Geometry):
    ends = g.seg.reshape(len(robot), 4, 2)
    valid = ~np.isnan(ends[..., 0])
    centre = np.nansum(ends, axis=1) / valid.sum(1)[:, None]
    dist = np.where(valid, np.linalg.norm(ends - centre[:, None], axis=-1), 0.0)
    return centre, dist.max(1) + np.nanmax(model.radius[robot], axis=1)


def candidate_conflicts(model, robot: np.ndarray, g: Geometry, usable: np.ndarray, margin: float):
    """Pairs ``(a, b)``, ``a < b``, of usable candidates of different robots that touch.

    For each pair of neighbouring robots (``CollisionModel.rr_pairs``), k-d trees over
    the bounding circles of their candidates' capsules find the pairs that may touch;
    the exact capsule clearance (``CollisionModel.rr_eval``) decides. Only
    candidates of two neighbours are ever paired (not every candidate with every
    other nearby one, which on a dense catalog is mostly pairs of one robot), and the
    exact test runs :data:`CHUNK` rows at a time.

    Raises
    ------
    InputError
        The catalog gives more than :data:`MAX_NEAR_PAIRS` pairs to test (a catalog
        far denser than one pointing can use): refused before they are allocated.
    """
    from scipy.spatial import cKDTree

    idx = np.flatnonzero(usable)
    if idx.size < 2 or not len(model.rr_pairs):
        return np.zeros((0, 2), dtype=np.intp)
    centre, rad = _bounding_circles(model, robot[idx], take(g, idx))
    order, indptr = _csr(robot[idx], model.n_robots)
    trees: dict = {}

    def tree(k):
        if k not in trees:
            trees[k] = cKDTree(centre[order[indptr[k] : indptr[k + 1]]])
        return trees[k]

    found_a, found_b, found_row, total = [], [], [], 0
    for row, (i, j) in enumerate(model.rr_pairs):
        if indptr[i + 1] == indptr[i] or indptr[j + 1] == indptr[j]:
            continue
        mine, theirs = order[indptr[i] : indptr[i + 1]], order[indptr[j] : indptr[j + 1]]
        reach = float(rad[mine].max() + rad[theirs].max()) + margin
        near = tree(i).sparse_distance_matrix(tree(j), reach, output_type="ndarray")
        ka, kb = mine[near["i"]], theirs[near["j"]]
        keep = near["v"] < rad[ka] + rad[kb] + margin
        total += int(keep.sum())
        if total > MAX_NEAR_PAIRS:
            raise InputError(
                f"the catalog gives more than {MAX_NEAR_PAIRS:,} pairs of candidates of "
                "neighbouring robots to test for collisions (a catalog far denser than one "
                "pointing can use, some thousand targets per robot); thin it or split it"
            )
        found_a.append(ka[keep])
        found_b.append(kb[keep])
        found_row.append(np.full(int(keep.sum()), row, dtype=np.intp))
    if not found_a:
        return np.zeros((0, 2), dtype=np.intp)
    a, b = idx[np.concatenate(found_a)], idx[np.concatenate(found_b)]
    prow = np.concatenate(found_row)
    hit = np.empty(len(a), dtype=bool)
    for sl in _chunks(len(a)):  # the rows' geometry a chunk at a time, not all at once
        c, *_ = model.rr_eval(prow[sl], take(g, a[sl]), take(g, b[sl]), gradients=False)
        hit[sl] = c < margin
    out = np.stack([np.minimum(a[hit], b[hit]), np.maximum(a[hit], b[hit])], axis=1)
    return np.unique(out, axis=0).astype(np.intp).reshape(-1, 2)
