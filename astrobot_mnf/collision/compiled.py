"""Compiled (numba) clearances of a subset of pairs: the per-step hot path.

:func:`compiled_pair_clearances` returns exactly what the numpy reference
:func:`astrobot_mnf.collision.pairs.numpy_pair_clearances` returns (tests compare
them to 1e-9 mm), but computes the capsule axes, the closest points and the
gradients inside one loop per pair kind, with no numpy temporaries: the numpy
kernel spends most of its time allocating and copying ``(M, K, 2)`` arrays.

The scalar code mirrors :mod:`astrobot_mnf.segments` and
:meth:`CollisionModel.rr_eval` / ``rf_eval`` / ``boundary_eval`` operation by
operation (same clamping order, same near-parallel refinement, first minimum on
ties), so witness choices and gradients agree with the reference. Absent alpha
capsules (nan span) are skipped, which is what the reference's ``nan -> inf``
does. Offline robots must already be at their parked angles (``model.prepare``);
like the reference, gradients are not zeroed for them here.

Compiled functions are cached on disk (``cache=True``): the first call after an
install compiles (seconds), later processes load the cache.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from astrobot_mnf.collision.clearance import Clearances
from astrobot_mnf.collision.model import ALPHA_SLOT, BETA_SLOT, NORMAL_EPS, CollisionModel
from astrobot_mnf.kernels import jit
from astrobot_mnf.numerics_compiled import sincos_scalar as _sincos
from astrobot_mnf.segments import NEAR_PARALLEL

# per-robot geometry row: elbow (2), alpha segment ends (4), beta segment ends (4)
_EX, _AX, _BX = 0, 2, 6
_GEO = 10


@dataclass(frozen=True)
class KernelArrays:
    """Flat float64 / intp arrays of a :class:`CollisionModel` the kernels read."""

    orientation: np.ndarray  #: (N,)
    base: np.ndarray  #: (N, 2)
    alpha_len: np.ndarray  #: (N,)
    span: np.ndarray  #: (N, 2, 2) capsule spans, alpha slot nan where absent
    radius: np.ndarray  #: (N, 2) capsule radii, buffer included
    rr_pairs: np.ndarray  #: (P, 2)
    rf_pairs: np.ndarray  #: (F, 2)
    obstacle_seg: np.ndarray  #: (K, 4) obstacle capsule axes x0, y0, x1, y1
    obstacle_radius: np.ndarray  #: (K,)
    use_alpha: bool  #: some robot has an alpha capsule (else only beta combos)
    field_radius: float  #: nan without a field boundary


# per model, dropped with it: arrays are rebuilt only for a new model
_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def kernel_arrays(model: CollisionModel) -> KernelArrays:
    """The model's :class:`KernelArrays`, built on first use and kept while the model lives."""
    hit = _CACHE.get(model)
    if hit is not None:
        return hit
    arr = model.arrays

    def flat(a, dtype=np.float64):
        # always a fresh writeable C array: numba compiles (and caches) one
        # specialisation per layout / read-only flag, so keep a single one
        return np.array(a, dtype=dtype, order="C", copy=True)

    ka = KernelArrays(
        orientation=flat(arr.orientation),
        base=flat(arr.base),
        alpha_len=flat(arr.alpha_len),
        span=flat(model.cap_span),
        radius=flat(model.radius),
        rr_pairs=flat(model.rr_pairs, np.intp).reshape(-1, 2),
        rf_pairs=flat(model.rf_pairs, np.intp).reshape(-1, 2),
        obstacle_seg=flat(model.obstacle_seg).reshape(-1, 4),
        obstacle_radius=flat(model.obstacle_radius).reshape(-1),
        use_alpha=bool(model.has_alpha.any()),
        field_radius=np.nan if model.field_radius is None else float(model.field_radius),
    )
    _CACHE[model] = ka
    return ka


def _c_array(a, dtype) -> np.ndarray:
    # a C-contiguous, writeable array: numba compiles one specialisation per array
    # layout and read-only flag, so every call must present the same types
    a = np.ascontiguousarray(a, dtype=dtype)
    return a if a.flags.writeable else a.copy()


def compiled_pair_clearances(
    model: CollisionModel,
    ang: np.ndarray,
    rr_idx: np.ndarray,
    rf_idx: np.ndarray,
    bd_idx: np.ndarray,
    gradients: bool = False,
):
    """Compiled :func:`~astrobot_mnf.collision.pairs.pair_clearances` (same contract).

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout.
    ang : ndarray, shape (N, 2)
        Joint angles, already ``model.prepare``-d (offline robots parked).
    rr_idx, rf_idx : ndarray of int
        Rows of ``model.rr_pairs`` and ``model.rf_pairs`` to evaluate.
    bd_idx : ndarray of int
        Robots whose field-boundary clearance is wanted (ignored without a boundary).
    gradients : bool
        Also return the gradients w.r.t. each robot's own ``(alpha, beta)``.

    Returns
    -------
    Clearances
    """
    ka = kernel_arrays(model)
    gradients = bool(gradients)  # one compiled signature: np.bool_ would compile again
    ang = _c_array(ang, np.float64)
    rr_idx, rf_idx, bd_idx = (_c_array(v, np.intp).reshape(-1) for v in (rr_idx, rf_idx, bd_idx))
    has_bd = not math.isnan(ka.field_radius)
    nb = len(bd_idx) if has_bd else 0

    def ng(k):
        return np.empty((k if gradients else 0, 2))

    rr, rf, bd = np.empty(len(rr_idx)), np.empty(len(rf_idx)), np.empty(nb)
    g_i, g_j, g_f, g_b = ng(len(rr_idx)), ng(len(rr_idx)), ng(len(rf_idx)), ng(nb)
    _all_pairs(
        ka.orientation, ka.base, ka.alpha_len, ka.span, ka.radius,
        ka.rr_pairs, ka.rf_pairs, ka.obstacle_seg, ka.obstacle_radius,
        ka.use_alpha, ka.field_radius, ang, rr_idx, rf_idx, bd_idx[:nb], gradients,
        rr, g_i, g_j, rf, g_f, bd, g_b,
    )  # fmt: skip
    if not gradients:
        g_i = g_j = g_f = g_b = None
    if not has_bd:
        bd = g_b = None
    return Clearances(rr, g_i, g_j, rf, g_f, bd, g_b)


# -- scalar geometry ----------------------------------------------------------
@jit
def _point_segment(px, py, ax, ay, bx, by):
    """Distance and witness of point p to segment [a, b] (as ``segments.point_segment``)."""
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    t = ((px - ax) * dx + (py - ay) * dy) / (dd if dd > 0 else 1.0)
    t = min(max(t, 0.0), 1.0)
    wx, wy = ax + t * dx, ay + t * dy
    ex, ey = px - wx, py - wy
    return math.sqrt(ex * ex + ey * ey), wx, wy


@jit
def _orient(ox, oy, ux, uy, vx, vy):
    return (ux - ox) * (vy - oy) - (uy - oy) * (vx - ox)


@jit
def _refine(p0x, p0y, p1x, p1y, q0x, q0y, q1x, q1y):
    """Nearly parallel segments: best end-point candidate, or the crossing point."""
    d, wx, wy = _point_segment(p0x, p0y, q0x, q0y, q1x, q1y)
    best, px, py, qx, qy = d, p0x, p0y, wx, wy
    d, wx, wy = _point_segment(p1x, p1y, q0x, q0y, q1x, q1y)
    if d < best:
        best, px, py, qx, qy = d, p1x, p1y, wx, wy
    d, wx, wy = _point_segment(q0x, q0y, p0x, p0y, p1x, p1y)
    if d < best:
        best, px, py, qx, qy = d, wx, wy, q0x, q0y
    d, wx, wy = _point_segment(q1x, q1y, p0x, p0y, p1x, p1y)
    if d < best:
        best, px, py, qx, qy = d, wx, wy, q1x, q1y
    a0 = _orient(p0x, p0y, p1x, p1y, q0x, q0y)
    a1 = _orient(p0x, p0y, p1x, p1y, q1x, q1y)
    b0 = _orient(q0x, q0y, q1x, q1y, p0x, p0y)
    b1 = _orient(q0x, q0y, q1x, q1y, p1x, p1y)
    if a0 * a1 < 0 and b0 * b1 < 0:
        r = a0 / (a0 - a1)
        x, y = q0x + r * (q1x - q0x), q0y + r * (q1y - q0y)
        return 0.0, x, y, x, y
    return best, px, py, qx, qy


@jit
def _segment_segment(p0x, p0y, p1x, p1y, q0x, q0y, q1x, q1y):
    """Distance and witnesses of two segments (as ``segments.segment_segment``)."""
    d1x, d1y = p1x - p0x, p1y - p0y
    d2x, d2y = q1x - q0x, q1y - q0y
    rx, ry = p0x - q0x, p0y - q0y
    a = d1x * d1x + d1y * d1y
    e = d2x * d2x + d2y * d2y
    b = d1x * d2x + d1y * d2y
    c = d1x * rx + d1y * ry
    f = d2x * rx + d2y * ry
    denom = a * e - b * b
    a_safe = a if a > 0 else 1.0
    e_safe = e if e > 0 else 1.0
    s = 0.0 if denom <= 0.0 else min(max((b * f - c * e) / denom, 0.0), 1.0)
    t = (b * s + f) / e_safe
    if t < 0.0:
        s = min(max(-c / a_safe, 0.0), 1.0)
    elif t > 1.0:
        s = min(max((b - c) / a_safe, 0.0), 1.0)
    t = min(max(t, 0.0), 1.0)
    if not a > 0:
        s = 0.0
    if not e > 0:
        t = 0.0
    if denom <= NEAR_PARALLEL * a * e:
        return _refine(p0x, p0y, p1x, p1y, q0x, q0y, q1x, q1y)
    wpx, wpy = p0x + s * d1x, p0y + s * d1y
    wqx, wqy = q0x + t * d2x, q0y + t * d2y
    ex, ey = wqx - wpx, wqy - wpy
    return math.sqrt(ex * ex + ey * ey), wpx, wpy, wqx, wqy


@jit
def _place(robots, ori, base, alen, span, ang, geo):
    """Fill ``geo[r]`` (elbow, alpha and beta segment ends) of every robot r listed."""
    for r in robots:
        ta = ori[r] + ang[r, 0]
        tb = ta + ang[r, 1]
        uay, uax = _sincos(ta)
        uby, ubx = _sincos(tb)
        bx, by = base[r, 0], base[r, 1]
        ex, ey = bx + alen[r] * uax, by + alen[r] * uay
        geo[r, _EX], geo[r, _EX + 1] = ex, ey
        for k in range(2):
            geo[r, _AX + 2 * k] = bx + span[r, ALPHA_SLOT, k] * uax
            geo[r, _AX + 2 * k + 1] = by + span[r, ALPHA_SLOT, k] * uay
            geo[r, _BX + 2 * k] = ex + span[r, BETA_SLOT, k] * ubx
            geo[r, _BX + 2 * k + 1] = ey + span[r, BETA_SLOT, k] * uby


@jit
def _grad(sign, nx, ny, wx, wy, bx, by, ex, ey, slot):
    # d|w - x|/dq along n for a point w fixed to the arm (see CollisionModel._grad):
    # alpha rotates w about the base b, beta about the elbow e (beta arm only).
    # Scalars only: array arguments to a helper cost reference counting per call.
    ga = sign * ((wx - bx) * ny - (wy - by) * nx)
    if slot == BETA_SLOT:
        return ga, sign * ((wx - ex) * ny - (wy - ey) * nx)
    return ga, sign * 0.0


@jit
def _unit(x, y, d):
    # the reference divides by d, or by inf (giving 0) where the normal is undefined
    if d > NORMAL_EPS:
        return x / d, y / d
    return 0.0, 0.0


@jit
def _seg_off(slot):
    return _AX if slot == ALPHA_SLOT else _BX


# -- pair loops ---------------------------------------------------------------
@jit
def _rr_loop(base, span, radius, rr_pairs, use_alpha, geo, rr_idx, grad, out, g_i, g_j):
    s_lo = ALPHA_SLOT if use_alpha else BETA_SLOT
    for k in range(len(rr_idx)):
        p = rr_idx[k]
        i, j = rr_pairs[p, 0], rr_pairs[p, 1]
        best, bd, bwx, bwy, bvx, bvy, bsi, bsj = np.inf, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0
        for si in range(s_lo, 2):  # combos in the reference order: (A,A) (A,B) (B,A) (B,B)
            if math.isnan(span[i, si, 0]):
                continue
            oi = _seg_off(si)
            for sj in range(s_lo, 2):
                if math.isnan(span[j, sj, 0]):
                    continue
                oj = _seg_off(sj)
                d, wx, wy, vx, vy = _segment_segment(
                    geo[i, oi], geo[i, oi + 1], geo[i, oi + 2], geo[i, oi + 3],
                    geo[j, oj], geo[j, oj + 1], geo[j, oj + 2], geo[j, oj + 3],
                )  # fmt: skip
                c = d - radius[i, si] - radius[j, sj]
                if c < best:
                    best, bd, bwx, bwy, bvx, bvy, bsi, bsj = c, d, wx, wy, vx, vy, si, sj
        out[k] = best
        if grad:
            nx, ny = _unit(bvx - bwx, bvy - bwy, bd)
            g_i[k, 0], g_i[k, 1] = _grad(
                -1.0, nx, ny, bwx, bwy, base[i, 0], base[i, 1], geo[i, 0], geo[i, 1], bsi
            )
            g_j[k, 0], g_j[k, 1] = _grad(
                1.0, nx, ny, bvx, bvy, base[j, 0], base[j, 1], geo[j, 0], geo[j, 1], bsj
            )


@jit
def _rf_loop(base, span, radius, rf_pairs, oseg, orad, use_alpha, geo, rf_idx, grad, out, g_f):
    s_lo = ALPHA_SLOT if use_alpha else BETA_SLOT
    for k in range(len(rf_idx)):
        p = rf_idx[k]
        i, f = rf_pairs[p, 0], rf_pairs[p, 1]
        x0, y0, x1, y1 = oseg[f, 0], oseg[f, 1], oseg[f, 2], oseg[f, 3]
        disc = x0 == x1 and y0 == y1
        best, bd, bwx, bwy, bvx, bvy, bs = np.inf, 0.0, 0.0, 0.0, x0, y0, 0
        for s in range(s_lo, 2):
            if math.isnan(span[i, s, 0]):
                continue
            o = _seg_off(s)
            if disc:
                d, wx, wy = _point_segment(
                    x0, y0, geo[i, o], geo[i, o + 1], geo[i, o + 2], geo[i, o + 3]
                )
                vx, vy = x0, y0
            else:
                d, wx, wy, vx, vy = _segment_segment(
                    geo[i, o], geo[i, o + 1], geo[i, o + 2], geo[i, o + 3], x0, y0, x1, y1
                )
            c = d - radius[i, s] - orad[f]
            if c < best:
                best, bd, bwx, bwy, bvx, bvy, bs = c, d, wx, wy, vx, vy, s
        out[k] = best
        if grad:
            nx, ny = _unit(bvx - bwx, bvy - bwy, bd)
            g_f[k, 0], g_f[k, 1] = _grad(
                -1.0, nx, ny, bwx, bwy, base[i, 0], base[i, 1], geo[i, 0], geo[i, 1], bs
            )


@jit
def _bd_loop(base, span, radius, field_r, geo, bd_idx, grad, out, g_b):
    for k in range(len(bd_idx)):
        r = bd_idx[k]
        best, bn, bx, by, bs = -np.inf, 0.0, 0.0, 0.0, BETA_SLOT
        for s in range(2):  # ends in the reference order: alpha 0, alpha 1, beta 0, beta 1
            if math.isnan(span[r, s, 0]):
                continue
            o = _seg_off(s)
            for e in range(2):
                x, y = geo[r, o + 2 * e], geo[r, o + 2 * e + 1]
                nrm = math.sqrt(x * x + y * y)  # numerics.hypot
                ext = nrm + radius[r, s]
                if ext > best:
                    best, bn, bx, by, bs = ext, nrm, x, y, s
        out[k] = field_r - best
        if grad:
            nx, ny = _unit(bx, by, bn)
            g_b[k, 0], g_b[k, 1] = _grad(
                -1.0, nx, ny, bx, by, base[r, 0], base[r, 1], geo[r, 0], geo[r, 1], bs
            )


@jit
def _eval_rows(
    ori, base, alen, span, radius, rr_pairs, rf_pairs, oseg, orad, use_alpha, field_r,
    ang, rr_idx, rf_idx, bd_idx, grad, rr, g_i, g_j, rf, g_f, bd, g_b,
):  # fmt: skip
    # the body of _all_pairs, a helper so that other kernels (the guard's) can call it
    # geometry of the robots the rows involve, each placed once (O(rows), not O(N))
    n = len(ori)
    need = np.zeros(n, dtype=np.bool_)
    robots = np.empty(2 * len(rr_idx) + len(rf_idx) + len(bd_idx), dtype=np.intp)
    m = 0
    for k in range(len(robots)):
        if k < 2 * len(rr_idx):
            r = rr_pairs[rr_idx[k // 2], k % 2]
        elif k < 2 * len(rr_idx) + len(rf_idx):
            r = rf_pairs[rf_idx[k - 2 * len(rr_idx)], 0]
        else:
            r = bd_idx[k - 2 * len(rr_idx) - len(rf_idx)]
        if not need[r]:
            need[r] = True
            robots[m] = r
            m += 1
    geo = np.empty((n, _GEO))
    _place(robots[:m], ori, base, alen, span, ang, geo)
    _rr_loop(base, span, radius, rr_pairs, use_alpha, geo, rr_idx, grad, rr, g_i, g_j)
    _rf_loop(base, span, radius, rf_pairs, oseg, orad, use_alpha, geo, rf_idx, grad, rf, g_f)
    if not math.isnan(field_r):
        _bd_loop(base, span, radius, field_r, geo, bd_idx, grad, bd, g_b)


@jit
def _all_pairs(
    ori, base, alen, span, radius, rr_pairs, rf_pairs, oseg, orad, use_alpha, field_r,
    ang, rr_idx, rf_idx, bd_idx, grad, rr, g_i, g_j, rf, g_f, bd, g_b,
):  # fmt: skip
    _eval_rows(
        ori, base, alen, span, radius, rr_pairs, rf_pairs, oseg, orad, use_alpha, field_r,
        ang, rr_idx, rf_idx, bd_idx, grad, rr, g_i, g_j, rf, g_f, bd, g_b,
    )  # fmt: skip
