"""Direct full-speed moves with a delayed joint, and the search that places them.

In the view of a plan in which every robot starts together (see :mod:`.shortcut`),
the motion time is set by the robot that finishes last. The fastest a robot can
go is a *direct* move: each joint straight from its start to its end at full speed.
A robot that must sweep its alpha arm through its neighbours while its beta arm is
still out cannot do that, but it can nearly: beta at full speed from the start and
alpha at full speed after a short delay ``d`` (its arm retracts first), finishing
after ``max(beta steps, d + alpha steps)`` steps. A neighbour with time to spare gets
out of its way by folding first (:func:`fold_first`: beta, then alpha, as far as the
goal horizon allows).

:func:`place_direct` tries, for one late robot, the delays in order of finish time,
and when none is certified, folds its neighbours first and tries again. Every change
is certified by :class:`~astrobot_mnf.trajectories.localcheck.LocalCheck` against the
current field (the same Lipschitz bound as ``verify``), so the field stays
collision-free change by change; changes that do not make the robot earlier are
undone.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from astrobot_mnf.trajectories.polyline import polyline_candidates

#: Delays of the lagging joint are tried every ``DELAY_STRIDE`` samples.
DELAY_STRIDE = 2

#: Plan samples from which :func:`place_polyline_tail` leaves the plan for its simplified
#: path (0: :func:`place_direct`).
POLYLINE_STARTS = (0, 24, 48, 96)

#: Neighbours moved out of the way of one late robot before it gives up.
BLOCKER_ROUNDS = 4


def coarse_lags(n: int) -> list[int]:
    """Indices the lag scan of :func:`_direct` tries first among ``n`` options: 0, 1,
    then doubling, and the last (a few tries reach the long lags of a blocked robot)."""
    out, k = [0], 1
    while k < n:
        out.append(k)
        k *= 2
    return sorted(set(out + [n - 1])) if n else []


def delayed(p0: np.ndarray, p1: np.ndarray, step: float, delay: tuple[int, int]) -> np.ndarray:
    """Samples (excluding ``p0``, ending exactly at ``p1``) of a direct move.

    Joint ``j`` holds still for ``delay[j]`` samples, then moves ``step`` per sample
    straight to its end value, so no joint moves more than ``step`` per sample.

    Parameters
    ----------
    p0, p1 : ndarray, shape (2,)
        Start and end angles (rad).
    step : float
        Largest joint move per sample (rad).
    delay : (int, int)
        Samples each joint waits before it moves.

    Returns
    -------
    ndarray, shape (n, 2)
        ``n = max_j(delay[j] + ceil(|p1[j] - p0[j]| / step))``, at least 1.
    """
    d = p1 - p0
    steps = np.ceil(np.abs(d) / step - 1e-9).astype(int)
    lag = np.where(steps > 0, np.asarray(delay, dtype=int), 0)
    n = max(int((lag + steps).max()), 1)
    k = np.arange(1, n + 1)[:, None]
    out = p0 + np.sign(d) * np.minimum(np.clip(k - lag, 0, None) * step, np.abs(d))
    out[-1] = p1
    return out


def joint_steps(p0: np.ndarray, p1: np.ndarray, step: float) -> np.ndarray:
    """Samples each joint needs at full speed from ``p0`` to ``p1`` (shape (2,))."""
    return np.ceil(np.abs(p1 - p0) / step - 1e-9).astype(int)


def fold_first(p0: np.ndarray, p1: np.ndarray, step: float, goal: int) -> np.ndarray:
    """A direct move whose alpha waits for beta as long as it can and still ends by ``goal``."""
    sa, sb = joint_steps(p0, p1, step)
    return delayed(p0, p1, step, (int(max(min(sb, goal - sa), 0)), 0))


def lag_orders(p0: np.ndarray, p1: np.ndarray, step: float, finish: int) -> list:
    """Per lagging joint, the delays ``(d_alpha, d_beta)`` whose move ends before ``finish``.

    Either joint may lag (beta first suits a view that ends at the fold, alpha first
    one that starts there); the lag keeps an arm clear of its neighbours. Each list
    runs from the shortest lag (the fastest move) to the longest.
    """
    sa, sb = (int(s) for s in joint_steps(p0, p1, step))
    out = []
    for j in (0, 1):
        lags = []
        for lag in range(0, max(finish, 0), DELAY_STRIDE):
            delay = (lag, 0) if j == 0 else (0, lag)
            if max(sa + delay[0], sb + delay[1]) < finish:
                lags.append(delay)
        if lags:
            out.append(lags)
    return out


def place_direct(search, i: int) -> bool:
    """Make late robot ``i`` direct (with the smallest delay certified), or else
    :mod:`.polyline` fast along its own simplified path; True on success.

    When no move is certified, the neighbour that blocked most of the tries
    (:attr:`.localcheck.LocalCheck.blockers`) folds first, or else moves directly or
    along its simplified path, if that is certified, and robot ``i`` tries again (up
    to :data:`BLOCKER_ROUNDS` neighbours). Neighbours moved for nothing are put back.
    A robot whose neighbourhood has not changed since its last failure is not tried
    again (``search.unchanged``).

    ``search`` is the shortcut search (:class:`.shortcut._Search`): its view, step,
    goal, check, counters, ``write`` and ``out_of_time``.
    """
    if search.unchanged("direct", i):
        return False
    saved: dict[int, np.ndarray] = {}
    for _ in range(BLOCKER_ROUNDS + 1):
        blockers = _direct(search, i)
        if blockers is None:
            return True
        more = _polyline(search, i)
        if more is None:
            return True
        blockers.update(more)
        moved = False
        for j, _count in blockers.most_common():
            if j in saved or not search.online[j] or search.out_of_time():
                continue
            old = search.view[:, j].copy()
            if _move_aside(search, j):
                saved[j], moved = old, True
                break
        if not moved:
            break
    for j, old in saved.items():  # moving the neighbours did not help: put them back
        search.write(j, 0, old)
    search.failed("direct", i)
    return False


def _polyline(search, i: int, starts=(0,)) -> Counter | None:
    """Robot ``i`` along its simplified path at full speed (:mod:`.polyline`) from
    the first of ``starts`` (plan samples) where one is certified, the fastest first;
    None when one was accepted, else how often each neighbour blocked the tries."""
    r = search.view[:, i]
    f = search.finish(i)
    blockers: Counter = Counter()
    for a in starts:
        if a >= f:
            break
        for move in polyline_candidates(r[a : f + 1], search.step, f - a):
            if search.out_of_time():
                return blockers
            col = _column(search, r[a], move, r[f], a)
            if col is None:
                continue
            if search._try(i, a + 1, col):
                return None
            blockers.update(search.check.blockers)
    return blockers


def place_polyline_tail(search, i: int) -> bool:
    """Robot ``i`` follows its plan to one of :data:`POLYLINE_STARTS` (after 0), then its
    simplified path at full speed; True when one was accepted (not tried again while
    its neighbourhood and its own motion are unchanged)."""
    if search.unchanged("polyline", i, own=True):
        return False
    if _polyline(search, i, POLYLINE_STARTS[1:]) is None:
        return True
    search.failed("polyline", i, own=True)
    return False


def _move_aside(search, j: int) -> bool:
    """Neighbour ``j`` folds first, or else moves directly, or along its simplified
    path (ending earlier than it does), if certified."""
    r = search.view[:, j]
    f = search.finish(j)
    moves = [
        fold_first(r[0], r[f], search.step, search.goal_of(j)),
        delayed(r[0], r[f], search.step, (0, 0)),
        *polyline_candidates(r[: f + 1], search.step, f),
    ]
    for move in moves:
        if search.out_of_time():
            return False
        col = _column(search, r[0], move, r[f])
        if col is not None and not np.array_equal(col, r[1:]) and search._try(j, 1, col):
            return True
    return False


def _column(search, p0, move: np.ndarray, p1, start: int = 0):
    """Robot column from sample ``start + 1`` on: ``move``, then holding ``p1``; None
    if too long."""
    n = len(search.view) - 1 - start
    if len(move) > n:
        return None
    return np.concatenate([move, np.repeat(p1[None], n - len(move), axis=0)])


def _direct(search, i: int) -> Counter | None:
    """The fastest certified delayed move of robot ``i``; None when one was accepted,
    else how often each neighbour blocked the tries.

    Lags are scanned at doubling indices from the shortest (:func:`coarse_lags`);
    below the first certified one the search bisects, taking certification as
    monotone there.
    """
    r = search.view[:, i]
    f = search.finish(i)
    best = None
    blockers: Counter = Counter()
    for lags in lag_orders(r[0], r[f], search.step, f):
        cols = [_column(search, r[0], delayed(r[0], r[f], search.step, d), r[f]) for d in lags]
        ok: dict[int, bool] = {}

        def good(k, cols=cols, ok=ok):
            if k not in ok:
                search.tried += 1
                ok[k] = cols[k] is not None and search.check.ok(i, 1, cols[k])
                if not ok[k]:
                    blockers.update(search.check.blockers)
            return ok[k]

        # coarse scan from the shortest lag, then bisect back into the last gap
        coarse = coarse_lags(len(lags))
        n_hit = next((n for n, k in enumerate(coarse) if good(k)), None)
        if n_hit is None:
            continue
        lo, hi = (coarse[n_hit - 1] if n_hit else -1), coarse[n_hit]
        while hi - lo > 1 and not search.out_of_time():
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if good(mid) else (mid, hi)
        end = search.finish_of(cols[hi])
        if best is None or end < best[0]:
            best = (end, cols[hi])
    if best is None:
        return blockers
    search.write(i, 1, best[1])
    search.accepted += 1
    return None
