"""Group moves: the late robot direct while a blocking neighbour is held back, certified together.

On the fields where the robot that sets the motion time is the one whose travel *is*
the lower bound (an alpha swing of nearly 360 deg), that robot starts, in the view of
:mod:`.shortcut`, with its beta arm out among its neighbours: its alpha may swing only
after a lag, and every lag shorter than the plan's collides with one neighbour that
swings the same way at full speed. That neighbour has time to spare (it finishes long
before the goal horizon), so it can *wait*: hold its start pose for ``w`` samples and
then follow its own path unchanged (:func:`held`). In time order that is the neighbour
arriving at its target earlier and standing there while the late robot swings past.

Neither change is certified alone: the held neighbour collides with the late robot's
old motion (which was fitted to the neighbour's old motion), and the faster late robot
collides with the neighbour's old motion. :func:`certify_group` certifies several
robots' new motions together with :class:`~astrobot_mnf.trajectories.localcheck.LocalCheck`:
each robot of the group is checked with the other members already at their new motion,
so every pair with a changed end is measured over every changed step (see its
docstring). :func:`place_with_held_neighbour` searches the late robot's lags (shortest
first, doubling, then bisected) and, for the neighbour that blocks each lag, its holds
(shortest first).
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.trajectories.profiles import coarse_lags, delayed, joint_steps, lag_orders
from astrobot_mnf.trajectories.timing import STILL, moving_steps

#: Holds of a blocking neighbour are tried every ``HOLD_STRIDE`` samples.
HOLD_STRIDE = 8

#: The filter before a group's certificate looks at every ``FILTER_EVERY``-th sample
#: of the neighbour's new motion (a contact with a third robot lasts longer).
FILTER_EVERY = 4

#: Common waits shorter than this (samples) are not taken out by :func:`start_waiting_earlier`.
MIN_SHIFT = 8

#: Robots dropped from the shifted group (those whose certificate failed) before giving up.
SHIFT_ROUNDS = 4


def held(path: np.ndarray, finish: int, wait: int, n: int) -> np.ndarray | None:
    """Samples ``1 .. n`` of a robot that holds ``path[0]`` for ``wait`` samples, then
    follows ``path[1 : finish + 1]``, then holds ``path[finish]``; None if too long.

    Joint speeds are those of ``path`` (holding is standing still).
    """
    if wait + finish > n:
        return None
    col = np.concatenate([np.repeat(path[:1], wait, axis=0), path[1 : finish + 1]])
    return np.concatenate([col, np.repeat(path[finish : finish + 1], n - len(col), axis=0)])


def certify_group(search, cols: dict[int, np.ndarray]) -> bool:
    """Whether robots ``cols`` (index -> new samples from 1 on) may move together.

    Each member ``m`` is checked by ``search.check.ok(m, 1, cols[m])`` against the field
    with the *other* members already at their new motion (written tentatively into
    ``search.view`` and put back). That covers every pair: a pair of ``m`` and a robot
    outside the group at every step in which ``m`` changed (elsewhere neither changed);
    a pair of two members at every step in which either changed, with the other at its
    new motion. The field is left as it was; ``search.check.blockers`` holds the first
    failing member's blockers.
    """
    view = search.view
    old = {m: view[1:, m].copy() for m in cols}
    try:
        for m in cols:
            for o in cols:
                view[1:, o] = old[o] if o == m else cols[o]
            if not search.check.ok(m, 1, cols[m]):
                return False
        return True
    finally:
        for m, col in old.items():
            view[1:, m] = col


def _holds(search, j: int, finish: int) -> list[np.ndarray]:
    """Columns of neighbour ``j`` that end before sample ``finish`` (the late robot's
    new finish): held ``HOLD_STRIDE, 2 HOLD_STRIDE, ...`` samples on its own path,
    then folding first (:func:`.profiles.delayed`: beta at once, alpha after
    ``0, HOLD_STRIDE, ...`` samples), each family shortest first."""
    r = search.view[:, j]
    fj = search.finish(j)
    n = len(search.view) - 1
    out = [held(r, fj, w, n) for w in range(HOLD_STRIDE, finish - fj, HOLD_STRIDE)]
    sa, sb = joint_steps(r[0], r[fj], search.step)
    for w in range(0, finish - max(sa, sb), HOLD_STRIDE):
        move = delayed(r[0], r[fj], search.step, (w, 0))
        if len(move) <= n:
            out.append(np.concatenate([move, np.repeat(r[fj : fj + 1], n - len(move), 0)]))
    return [c for c in out if c is not None and not np.array_equal(c, r[1:])]


def _with_held(search, i: int, col: np.ndarray, finish: int) -> dict[int, np.ndarray] | None:
    """Robot ``i`` on ``col`` (just rejected) with the neighbour that blocked it first
    held back or folding first (:func:`_holds`, the first certified); the group's new
    columns, else None."""
    blockers = [j for j in search.check.blockers if search.online[j]]
    if len(blockers) != 1:
        return None  # an obstacle, the boundary or two robots at once: no single wait frees it
    j = blockers[0]
    c, partners = search.check.sample_clearances(i, col)
    if (c[:, partners != j] < search.check.margin).any():
        return None  # another robot (or an obstacle) is in the way too: holding j is not enough
    holds = _holds(search, j, finish)
    if not holds:
        return None
    # the pair itself at the samples first, every hold at once: most holds fail there
    aj = np.concatenate(holds)
    ai = np.tile(col, (len(holds), 1))
    c = search.check.pair_clearances(i, j, ai, aj).reshape(len(holds), -1)
    free = np.flatnonzero(c.min(axis=1) >= search.check.margin)
    for cj in (holds[k] for k in free.tolist()):
        if search.out_of_time():
            return None
        cn, others = search.check.sample_clearances(j, cj, FILTER_EVERY)
        if (cn[:, others != i] < search.check.margin).any():
            continue  # j's new motion meets a third robot (or an obstacle) at a sample
        search.tried += 1
        if certify_group(search, {i: col, j: cj}):
            return {i: col, j: cj}
    return None


def place_with_held_neighbour(search, i: int) -> bool:
    """Make late robot ``i`` direct with a shorter lag than it has (of the joint that
    starts later now), holding back the neighbour that blocks it (see the module
    docstring); True when a group move was accepted (not tried again while the
    neighbourhood is unchanged).

    ``search`` is the shortcut search (:class:`.shortcut._Search`).
    """
    if search.unchanged("group", i, own=True):
        return False
    r = search.view[:, i]
    f = search.finish(i)
    n = len(search.view) - 1
    best = None
    # only the joint that lags now may lag less (the other one lagging is a different
    # motion, one place_direct has tried already)
    moving = np.abs(np.diff(r[: f + 1], axis=0)) > STILL
    late = int(np.argmax(np.where(moving.any(axis=0), np.argmax(moving, axis=0), 0)))
    for lags in lag_orders(r[0], r[f], search.step, f):
        if not all(d[1 - late] == 0 for d in lags):
            continue
        moves = [delayed(r[0], r[f], search.step, d) for d in lags]
        found: dict[int, dict | None] = {}

        def group_at(k, moves=moves, found=found):
            if k not in found:
                m = moves[k]
                col = np.concatenate([m, np.repeat(r[f : f + 1], n - len(m), axis=0)])
                search.tried += 1
                if search.check.ok(i, 1, col):
                    found[k] = {i: col}
                else:
                    found[k] = None if search.out_of_time() else _with_held(search, i, col, len(m))
            return found[k]

        coarse = coarse_lags(len(lags))
        n_hit = next((c for c, k in enumerate(coarse) if group_at(k)), None)
        if n_hit is None:
            continue
        lo, hi = (coarse[n_hit - 1] if n_hit else -1), coarse[n_hit]
        while hi - lo > 1 and not search.out_of_time():
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if group_at(mid) else (mid, hi)
        if best is None or len(moves[hi]) < best[0]:
            best = (len(moves[hi]), found[hi])
    if best is None:
        search.failed("group", i, own=True)
        return False
    for m, col in best[1].items():
        search.write(m, 1, col)
    search.accepted += 1
    return True


def _leads(view: np.ndarray) -> np.ndarray:
    """Per robot, the first step in which it moves (``len(view) - 1`` if it never does)."""
    moving = moving_steps(view)
    return np.where(moving.any(axis=0), np.argmax(moving, axis=0), len(moving))


def _shifted(column: np.ndarray, w: int) -> np.ndarray:
    """``column`` (all samples) ``w`` samples earlier, holding its last sample."""
    return np.concatenate([column[w:], np.repeat(column[-1:], w, axis=0)])


def start_waiting_earlier(search, late: np.ndarray) -> bool:
    """Take out a wait that every late robot shares at the start of the view.

    A plan made in phases (a residual cluster solved while every other robot waits)
    makes every robot of the later phase late by the length of the earlier one. All
    robots that wait at least ``w`` samples at the start (``w`` the shortest wait of
    the ``late`` robots, a mask) start ``w`` samples earlier together: a pair of two of
    them keeps its relative motion, which was certified, so only the members with a
    neighbour outside the group are checked (:func:`certify_group`'s argument, with the
    others at their new motion). A member whose check fails keeps its old motion and
    the rest try again (:data:`SHIFT_ROUNDS` times). True when a shift was accepted.
    """
    view = search.view
    if not late.any():
        return False
    w = int(_leads(view[:, late]).min())  # the late robots first: usually no wait at all
    if w < MIN_SHIFT:
        return False
    lead = _leads(view)
    group = lead >= w
    pairs = search.check.model.rr_pairs
    for _ in range(SHIFT_ROUNDS):
        moved = np.flatnonzero(group & (lead < len(view) - 1))  # a still robot stays
        if not moved.size:
            return False
        cross = group[pairs[:, 0]] != group[pairs[:, 1]]
        edge = np.intersect1d(pairs[cross][group[pairs[cross]]], moved)
        old = view[:, moved].copy()
        view[:, moved] = _shifted(old, w)
        bad = []
        for m in edge.tolist():
            new = view[1:, m].copy()
            view[1:, m] = old[1:, np.searchsorted(moved, m)]
            search.tried += 1
            if not search.check.ok(m, 1, new):
                bad.append(m)
            view[1:, m] = new
        if not bad:
            search.version[moved] += 1
            search.accepted += 1
            return True
        view[:, moved] = old
        group[bad] = False
    return False
