"""The collision guard compiled: one kernel call per step, fast path and fallback search.

:func:`compiled_guard_step` returns exactly what :class:`~astrobot_mnf.coordination.guard.
MotionGuard`'s numpy reference returns (the accepted configuration and every robot's
fallback level; the golden fields compare whole planned paths bit for bit). It runs the
same three stages without numpy temporaries or Python between them:

1. the near pairs (``nearpairs.near_pairs``): pairs whose clearance exceeds both robots'
   motion bounds by more than the margin are safe for every fallback; when no pair is
   near, every proposed move stands;
2. the fallback search (``MotionGuard._settle``): candidate moves are bumped to the next
   fallback, robot by robot, until no evaluated pair violates the swept-motion bound;
   only pairs whose robots changed their candidate are evaluated again, with the pair
   kernel of :mod:`astrobot_mnf.collision.compiled`;
3. the two rounds for starved pairs (both robots standing still): the higher index
   stands while the lower tries again.

Each stage mirrors the reference operation by operation: a candidate is
``q_old + fallback * step``, a bound is ``|da| R_alpha + |db| R_beta``, a pair is bad when
``c1 <= m`` or ``c0 + c1 - B <= 2 m`` with ``m = min(margin, c0 / 4)``.
"""

from __future__ import annotations

import math

import numpy as np

from astrobot_mnf.collision.compiled import _eval_rows, kernel_arrays
from astrobot_mnf.kernels import jit


def compiled_guard_step(model, q_old, q_prop, moving, reach, cache, margin, fallbacks):
    """Accepted configuration (N, 2) and fallback level (N,) of one step (see the module).

    Parameters
    ----------
    model : CollisionModel
    q_old, q_prop : ndarray, shape (N, 2)
        Current (collision-free) and proposed configurations (rad).
    moving : ndarray of bool, shape (N,)
    reach : ndarray, shape (N, 2)
        Lever arms of the alpha and beta joints (mm).
    cache : ClearanceCache
        Clearances at ``q_old`` of every pair that involves a moving robot.
    margin : float
        Clearance (mm) kept at and between samples.
    fallbacks : ndarray, shape (L, 2)
        The fallback moves as fractions of the proposed step; the last is "stay".
    """
    ka = kernel_arrays(model)
    return _guard_step(
        q_old, q_prop, np.asarray(moving, dtype=bool), reach, cache.rr, cache.rf, cache.bd,
        float(margin), fallbacks, ka.orientation, ka.base, ka.alpha_len, ka.span, ka.radius,
        ka.rr_pairs, ka.rf_pairs, ka.obstacle_seg, ka.obstacle_radius, ka.use_alpha,
        ka.field_radius,
    )  # fmt: skip


@jit
def _bad(c0, c1, bound, margin):
    # a pair closer than the margin keeps a quarter of its clearance as margin (guard.py)
    m = min(margin, 0.25 * c0)
    return c1 <= m or c0 + c1 - bound <= 2 * m


@jit
def _near_rows(moving, step, reach, rr_pairs, rf_pairs, c_rr, c_rf, c_bd, margin, has_bd):
    n = moving.size
    b = np.empty(n)
    for a in range(n):
        b[a] = abs(step[a, 0]) * reach[a, 0] + abs(step[a, 1]) * reach[a, 1]
    rr = np.empty(rr_pairs.shape[0], np.intp)
    k = 0
    for p in range(rr_pairs.shape[0]):
        i, j = rr_pairs[p, 0], rr_pairs[p, 1]
        if (moving[i] or moving[j]) and c_rr[p] - b[i] - b[j] <= margin:
            rr[k] = p
            k += 1
    rf = np.empty(rf_pairs.shape[0], np.intp)
    m = 0
    for p in range(rf_pairs.shape[0]):
        i = rf_pairs[p, 0]
        if moving[i] and c_rf[p] - b[i] <= margin:
            rf[m] = p
            m += 1
    bd = np.zeros(n, np.bool_)
    if has_bd:
        for a in range(n):
            bd[a] = c_bd[a] - b[a] <= margin
    return rr[:k], rf[:m], bd


@jit
def _place_candidates(level, q_old, step, fb, reach, q_try, mov, bound):
    # each robot's candidate q_old + fallback * step, whether it moves, its motion bound
    for a in range(q_old.shape[0]):
        lv = level[a]
        q_try[a, 0] = q_old[a, 0] + fb[lv, 0] * step[a, 0]
        q_try[a, 1] = q_old[a, 1] + fb[lv, 1] * step[a, 1]
        d0, d1 = abs(q_try[a, 0] - q_old[a, 0]), abs(q_try[a, 1] - q_old[a, 1])
        mov[a] = d0 != 0 or d1 != 0
        bound[a] = d0 * reach[a, 0] + d1 * reach[a, 1]


@jit
def _dirty_rows(dirty, rr_all, rf_all, bd_near, rr_pairs, rf_pairs, rr_sel, rr_pos, rf_sel,
                rf_pos, bd_sel):  # fmt: skip
    # the near rows with a robot whose candidate changed (and their positions in rr_all,
    # rf_all), and the near boundary robots among those robots
    kr = 0
    for t in range(rr_all.size):
        p = rr_all[t]
        if dirty[rr_pairs[p, 0]] or dirty[rr_pairs[p, 1]]:
            rr_sel[kr], rr_pos[kr] = p, t
            kr += 1
    kf = 0
    for t in range(rf_all.size):
        p = rf_all[t]
        if dirty[rf_pairs[p, 0]]:
            rf_sel[kf], rf_pos[kf] = p, t
            kf += 1
    kb = 0
    for a in range(dirty.size):
        if dirty[a] and bd_near[a]:
            bd_sel[kb] = a
            kb += 1
    return kr, kf, kb


@jit
def _skip_still(level, bump, q_old, step, fb, stay):
    # bumped robots skip the fallbacks that would not move them at all
    for _ in range(fb.shape[0]):
        skipped = False
        for a in range(level.size):
            lv = level[a]
            if bump[a] and lv < stay:
                if (
                    q_old[a, 0] + fb[lv, 0] * step[a, 0] == q_old[a, 0]
                    and q_old[a, 1] + fb[lv, 1] * step[a, 1] == q_old[a, 1]
                ):
                    level[a] = lv + 1
                    skipped = True
        if not skipped:
            return


@jit
def _settle(
    level, dirty, q_old, step, fb, reach, rr_all, rf_all, bd_near, c_rr, c_rf, c_bd, margin,
    ori, base, alen, span, radius, rr_pairs, rf_pairs, oseg, orad, use_alpha, field_r,
):  # fmt: skip
    n, n_lv = q_old.shape[0], fb.shape[0]
    stay = n_lv - 1
    has_bd = not math.isnan(field_r)
    nr, nf = rr_all.size, rf_all.size
    level, dirty = level.copy(), dirty.copy()
    # bad flags persist across rounds: a pair is evaluated again only when one of its
    # robots changed its candidate (flags over the near rows, indexed like rr_all / rf_all)
    bad_rr, bad_rf, bad_bd = np.zeros(nr, np.bool_), np.zeros(nf, np.bool_), np.zeros(n, np.bool_)
    q_try, bound = np.empty((n, 2)), np.empty(n)
    mov, bump = np.empty(n, np.bool_), np.empty(n, np.bool_)
    rr_sel, rr_pos = np.empty(nr, np.intp), np.empty(nr, np.intp)
    rf_sel, rf_pos = np.empty(nf, np.intp), np.empty(nf, np.intp)
    bd_sel = np.empty(n, np.intp)
    c1_rr, c1_rf, c1_bd = np.empty(nr), np.empty(nf), np.empty(n)
    no_grad = np.empty((0, 2))
    for _ in range(n_lv * n + 1):
        _place_candidates(level, q_old, step, fb, reach, q_try, mov, bound)
        kr, kf, kb = _dirty_rows(
            dirty, rr_all, rf_all, bd_near, rr_pairs, rf_pairs, rr_sel, rr_pos, rf_sel, rf_pos,
            bd_sel,
        )  # fmt: skip
        _eval_rows(
            ori, base, alen, span, radius, rr_pairs, rf_pairs, oseg, orad, use_alpha, field_r,
            q_try, rr_sel[:kr], rf_sel[:kf], bd_sel[:kb], False, c1_rr[:kr], no_grad, no_grad,
            c1_rf[:kf], no_grad, c1_bd[:kb], no_grad,
        )  # fmt: skip
        for s in range(kr):
            p = rr_sel[s]
            i, j = rr_pairs[p, 0], rr_pairs[p, 1]
            bad = _bad(c_rr[p], c1_rr[s], bound[i] + bound[j], margin)
            bad_rr[rr_pos[s]] = (mov[i] or mov[j]) and bad
        for s in range(kf):
            p = rf_sel[s]
            f = rf_pairs[p, 0]
            bad_rf[rf_pos[s]] = mov[f] and _bad(c_rf[p], c1_rf[s], bound[f], margin)
        if has_bd:
            for s in range(kb):
                a = bd_sel[s]
                bad_bd[a] = mov[a] and _bad(c_bd[a], c1_bd[s], bound[a], margin)
        for a in range(n):
            bump[a] = bad_bd[a]
        for t in range(nr):
            if bad_rr[t]:  # both robots of a violating pair shorten their moves
                bump[rr_pairs[rr_all[t], 0]] = True
                bump[rr_pairs[rr_all[t], 1]] = True
        for t in range(nf):
            if bad_rf[t]:
                bump[rf_pairs[rf_all[t], 0]] = True
        any_bump = False
        for a in range(n):
            bump[a] = bump[a] and mov[a]
            if bump[a]:
                level[a] += 1
                any_bump = True
        if not any_bump:
            return level
        _skip_still(level, bump, q_old, step, fb, stay)
        for a in range(n):
            dirty[a] = bump[a]
    return np.full(n, stay, np.intp)


@jit
def _guard_step(
    q_old, q_prop, moving, reach, c_rr, c_rf, c_bd, margin, fb,
    ori, base, alen, span, radius, rr_pairs, rf_pairs, oseg, orad, use_alpha, field_r,
):  # fmt: skip
    n, n_lv = q_old.shape[0], fb.shape[0]
    stay = n_lv - 1
    step = np.empty((n, 2))
    for a in range(n):
        step[a, 0] = q_prop[a, 0] - q_old[a, 0]
        step[a, 1] = q_prop[a, 1] - q_old[a, 1]
    has_bd = not math.isnan(field_r)
    rr_all, rf_all, bd_near = _near_rows(
        moving, step, reach, rr_pairs, rf_pairs, c_rr, c_rf, c_bd, margin, has_bd
    )
    level = np.empty(n, np.intp)
    for a in range(n):
        level[a] = 0 if moving[a] else stay
    near = rr_all.size > 0 or rf_all.size > 0
    for a in range(n):
        near = near or bd_near[a]
    if near:
        level = _settle(
            level, moving, q_old, step, fb, reach, rr_all, rf_all, bd_near, c_rr, c_rf, c_bd,
            margin, ori, base, alen, span, radius, rr_pairs, rf_pairs, oseg, orad, use_alpha,
            field_r,
        )  # fmt: skip
        for _ in range(2):
            starved = np.empty(n, np.bool_)
            any_starved = False
            for a in range(n):
                starved[a] = moving[a] and level[a] == stay
                any_starved = any_starved or starved[a]
            if not any_starved:
                break
            # both robots of a pair starved: each alone could take a short step, not both
            # at once; the higher index stands still while the lower tries again
            chosen = starved.copy()
            for t in range(rr_all.size):
                i, j = rr_pairs[rr_all[t], 0], rr_pairs[rr_all[t], 1]
                if starved[i] and starved[j]:
                    chosen[max(i, j)] = False
            start = level.copy()
            for a in range(n):
                if chosen[a]:
                    start[a] = 0
            level = _settle(
                start, chosen, q_old, step, fb, reach, rr_all, rf_all, bd_near, c_rr, c_rf,
                c_bd, margin, ori, base, alen, span, radius, rr_pairs, rf_pairs, oseg, orad,
                use_alpha, field_r,
            )  # fmt: skip
    q_new = np.empty((n, 2))
    for a in range(n):
        q_new[a, 0] = q_old[a, 0] + fb[level[a], 0] * step[a, 0]
        q_new[a, 1] = q_old[a, 1] + fb[level[a], 1] * step[a, 1]
    return q_new, level
