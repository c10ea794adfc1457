"""Vectorized two-arm kinematics: forward, inverse, Jacobians, limits.

Every function takes a :class:`~astrobot_mnf.layout.RobotArrays` (``layout.arrays``)
and an ``(N, 2)`` array of joint angles ``[alpha, beta]`` in radians, one row per
robot, and works on all robots at once. Lengths are millimetres.

World angles: the alpha arm points along ``theta_a = orientation + alpha`` and the
beta arm along ``theta_b = theta_a + beta``.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout.model import RobotArrays

ALPHA_ARM, BETA_ARM = 0, 1


def _unit(theta: np.ndarray) -> np.ndarray:
    s, c = nm.sincos(theta)
    return np.stack([c, s], axis=-1)


def _perp(theta: np.ndarray) -> np.ndarray:
    s, c = nm.sincos(theta)
    return np.stack([-s, c], axis=-1)


def arm_frame(
    orientation: np.ndarray, base: np.ndarray, alpha_len: np.ndarray, angles: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward kinematics of any set of rows: both arms' unit vectors and the elbow.

    The one place the joint angles become geometry: the functions below, the
    collision model's capsules and the workspace's patrol zones all use it.

    Parameters
    ----------
    orientation, alpha_len : ndarray, shape (...)
        Per-row alpha zero direction (rad) and alpha arm length (mm).
    base : ndarray, shape (..., 2)
        Per-row base position (mm).
    angles : ndarray, shape (..., 2)
        ``[alpha, beta]`` (rad).

    Returns
    -------
    u_alpha, u_beta, elbow : ndarray, each shape (..., 2)
    """
    angles = np.asarray(angles, dtype=float)
    ta = orientation + angles[..., 0]
    ua, ub = _unit(ta), _unit(ta + angles[..., 1])
    return ua, ub, base + np.asarray(alpha_len)[..., None] * ua


def arm_angles(arr: RobotArrays, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World angles ``(theta_a, theta_b)`` of the two arms, each ``(N,)``."""
    angles = np.asarray(angles, dtype=float)
    ta = arr.orientation + angles[..., 0]
    return ta, ta + angles[..., 1]


def elbow(arr: RobotArrays, angles: np.ndarray) -> np.ndarray:
    """Elbow (beta axis) positions ``(N, 2)``."""
    ta, _ = arm_angles(arr, angles)
    return arr.base + arr.alpha_len[:, None] * _unit(ta)


def arm_point(arr: RobotArrays, angles: np.ndarray, arm: int, s: np.ndarray) -> np.ndarray:
    """Point at distance ``s`` (mm, ``(N,)`` or scalar) along an arm axis, ``(N, 2)``.

    ``arm`` is :data:`ALPHA_ARM` (``s`` from the base) or :data:`BETA_ARM` (``s``
    from the elbow).
    """
    ta, tb = arm_angles(arr, angles)
    s = np.broadcast_to(np.asarray(s, float), ta.shape)
    if arm == ALPHA_ARM:
        return arr.base + s[:, None] * _unit(ta)
    return arr.base + arr.alpha_len[:, None] * _unit(ta) + s[:, None] * _unit(tb)


def fiber(arr: RobotArrays, angles: np.ndarray) -> np.ndarray:
    """Fiber positions ``(N, 2)``."""
    return arm_point(arr, angles, BETA_ARM, arr.beta_len)


def beta_segment(arr: RobotArrays, angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """End points ``(p0, p1)``, each ``(N, 2)``, of the beta collision segments."""
    return (
        arm_point(arr, angles, BETA_ARM, arr.beta_capsule[:, 0]),
        arm_point(arr, angles, BETA_ARM, arr.beta_capsule[:, 1]),
    )


def point_jacobian(arr: RobotArrays, angles: np.ndarray, arm: int, s: np.ndarray) -> np.ndarray:
    """Jacobian ``d p / d (alpha, beta)`` of the point at distance ``s`` on an arm.

    Returns
    -------
    ndarray, shape (N, 2, 2)
        ``J[n, :, 0]`` is the derivative of the point's ``(x, y)`` w.r.t. alpha,
        ``J[n, :, 1]`` w.r.t. beta (mm/rad).
    """
    ta, tb = arm_angles(arr, angles)
    s = np.broadcast_to(np.asarray(s, float), ta.shape)
    jac = np.zeros(ta.shape + (2, 2))
    if arm == ALPHA_ARM:
        jac[..., :, 0] = s[:, None] * _perp(ta)
        return jac
    along_b = s[:, None] * _perp(tb)
    jac[..., :, 0] = arr.alpha_len[:, None] * _perp(ta) + along_b
    jac[..., :, 1] = along_b
    return jac


def wrap(q: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Joint angles shifted by whole turns into ``[lo, lo + 2*pi)``.

    An angle already within ``[lo - tol, hi + tol]`` is kept as it is: otherwise a
    solution that rounding put just below ``lo`` would be carried a whole turn up,
    past ``hi``, and a reachable target at a joint limit would read as out of limits.

    Parameters
    ----------
    q, lo, hi : ndarray, broadcast together
        Angles and the joint's limits (rad).
    tol : float
        Tolerance (rad) of the limits, the one :func:`within_limits` applies.

    Returns
    -------
    ndarray
    """
    inside = (q >= lo - tol) & (q <= hi + tol)
    return np.where(inside, q, lo + np.mod(q - lo, 2 * np.pi))


def within_limits(
    arr: RobotArrays, angles: np.ndarray, tol: float = 1e-9, robots: np.ndarray | None = None
) -> np.ndarray:
    """Boolean ``(N,)``: each row's ``(alpha, beta)`` lies inside its robot's joint limits.

    ``robots`` gives the robot index of each row; by default row ``n`` is robot ``n``.
    """
    rows = slice(None) if robots is None else robots
    angles = np.asarray(angles, float)
    a, b = angles[..., 0], angles[..., 1]
    return (
        (a >= arr.alpha_limits[rows, 0] - tol)
        & (a <= arr.alpha_limits[rows, 1] + tol)
        & (b >= arr.beta_limits[rows, 0] - tol)
        & (b <= arr.beta_limits[rows, 1] + tol)
    )


def random_angles(arr: RobotArrays, rng: np.random.Generator) -> np.ndarray:
    """Joint angles ``(N, 2)`` drawn uniformly within each robot's joint limits."""
    u = rng.uniform(size=(len(arr.ids), 2))
    lo = np.stack([arr.alpha_limits[:, 0], arr.beta_limits[:, 0]], axis=1)
    hi = np.stack([arr.alpha_limits[:, 1], arr.beta_limits[:, 1]], axis=1)
    return lo + u * (hi - lo)


def inverse_branches(
    arr: RobotArrays,
    xy: np.ndarray,
    offset: np.ndarray | None = None,
    robots: np.ndarray | None = None,
    tol: float = 1e-9,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Both elbow branches of the inverse kinematics: the one solver of the package.

    A fiber at ``(bx, by)`` in the beta-arm frame is a fiber on a virtual beta arm
    of length ``hypot(bx, by)`` turned by ``atan2(by, bx)``: the two-link solution
    with that length, then the angle subtracted from beta.

    Parameters
    ----------
    arr : RobotArrays
        Robot parameters.
    xy : ndarray, shape (M, 2)
        Fiber targets in the focal-plane frame (mm).
    offset : ndarray, shape (M, 2) or (2,), optional
        Fiber offsets in the beta-arm frame (mm), not ``(0, 0)``; by default the
        fiber of :func:`fiber` (``(beta_len, 0)``), whose beta is left unwrapped.
    robots : ndarray of int, shape (M,), optional
        The robot index of each row (a robot may appear in several); by default
        row ``m`` is robot ``m``.
    tol : float
        Tolerance (mm) on reachability at the annulus edges.

    Returns
    -------
    angles : ndarray, shape (M, 2, 2)
        ``angles[m, k]`` is ``(alpha, beta)`` (rad) of branch ``k``: 0 with the
        virtual beta in ``[0, pi]``, 1 with it in ``[-pi, 0]``. Alpha, and the beta of
        an offset fiber, are shifted into the joint limits by :func:`wrap`.
    reach : ndarray of bool, shape (M,)
        The target lies in the (virtual) patrol annulus.
    fits : ndarray of bool, shape (M, 2)
        The branch's angles lie inside the joint limits (:func:`within_limits`).

    Raises
    ------
    InputError
        An offset of ``(0, 0)``, on the beta rotation axis.
    """
    rows = slice(None) if robots is None else robots
    xy = np.asarray(xy, float)
    a = arr.alpha_len[rows]
    if offset is None:
        b, shift = arr.beta_len[rows], None
    else:
        off = np.broadcast_to(np.asarray(offset, float), xy.shape)
        b = nm.hypot(off[:, 0], off[:, 1])
        if not np.all(b > 0):
            raise InputError("offset: a fiber offset of (0, 0) lies on the beta rotation axis")
        shift = nm.arctan2(off[:, 1], off[:, 0])
    d = xy - arr.base[rows]
    r2 = np.einsum("ij,ij->i", d, d)
    r = np.sqrt(r2)
    reach = (r <= a + b + tol) & (r >= np.abs(a - b) - tol)
    cosb = np.clip((r2 - a * a - b * b) / (2 * a * b), -1.0, 1.0)
    beta_pos = nm.arccos(cosb)
    phi = nm.arctan2(d[:, 1], d[:, 0]) - arr.orientation[rows]
    alo, ahi = arr.alpha_limits[rows, 0], arr.alpha_limits[rows, 1]
    blo, bhi = arr.beta_limits[rows, 0], arr.beta_limits[rows, 1]
    angles = np.empty((len(d), 2, 2))
    for k, beta in enumerate((beta_pos, -beta_pos)):
        sb, cb = nm.sincos(beta)
        angles[:, k, 0] = wrap(phi - nm.arctan2(b * sb, a + b * cb), alo, ahi)
        angles[:, k, 1] = beta if shift is None else wrap(beta - shift, blo, bhi)
    fits = np.stack([within_limits(arr, angles[:, k], robots=robots) for k in (0, 1)], axis=1)
    return angles, reach, fits


def _one_branch(solution, branch: int | None) -> tuple[np.ndarray, np.ndarray]:
    angles, reach, fits = solution
    if branch in (1, -1):
        ang, ok = angles[:, 0 if branch == 1 else 1], reach
    elif branch is None:
        ang = np.where(fits[:, :1], angles[:, 0], angles[:, 1])
        ok = reach & fits.any(axis=1)
    else:
        raise InputError(f"branch: expected +1, -1 or None, got {branch!r}")
    return np.where(ok[:, None], ang, np.nan), ok


def inverse(
    arr: RobotArrays, xy: np.ndarray, branch: int | None = None, tol: float = 1e-9
) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles that put each fiber on ``xy``.

    Parameters
    ----------
    arr : RobotArrays
        Robot parameters.
    xy : ndarray, shape (N, 2)
        Fiber targets in the focal-plane frame (mm).
    branch : {+1, -1, None}
        ``+1``: the elbow branch with ``beta >= 0`` (mod 2*pi, ``beta in [0, pi]``);
        ``-1``: ``beta in [-pi, 0]``; ``None``: the first branch, ``+1`` then ``-1``,
        whose angles lie inside the joint limits.
    tol : float
        Tolerance (mm) on reachability at the annulus edges.

    Returns
    -------
    angles : ndarray, shape (N, 2)
        ``[alpha, beta]`` (rad), alpha wrapped into the alpha limits (:func:`wrap`);
        ``nan`` rows where ``ok`` is False.
    ok : ndarray of bool, shape (N,)
        The target is reachable (within the patrol annulus and, for
        ``branch=None``, by a branch the joint limits allow).
    """
    return _one_branch(inverse_branches(arr, xy, tol=tol), branch)


def patrol_radii(
    arr: RobotArrays, offset: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Inner and outer fiber radius ``(N,)`` reachable within the beta limits.

    The fiber radius ``sqrt(a^2 + b^2 + 2ab cos(beta))`` is monotone in
    ``|beta|`` on ``[0, pi]``, so the extremes lie at the limits or at 0 / pi.

    Parameters
    ----------
    arr : RobotArrays
        Robot parameters.
    offset : ndarray, shape (N, 2) or (2,), optional
        A fiber off the beta arm axis (as in :func:`inverse_branches`): the radii of
        its virtual beta arm, whose limits are beta's turned by the offset's angle.

    Returns
    -------
    rmin, rmax : ndarray, shape (N,)
    """
    a, b = arr.alpha_len, arr.beta_len
    lo, hi = arr.beta_limits[:, 0], arr.beta_limits[:, 1]
    if offset is not None:
        off = np.broadcast_to(np.asarray(offset, float), arr.base.shape)
        b = nm.hypot(off[:, 0], off[:, 1])
        shift = nm.arctan2(off[:, 1], off[:, 0])
        lo, hi = lo + shift, hi + shift
    cands = np.stack([lo, hi], axis=1)
    rad = np.sqrt(a[:, None] ** 2 + b[:, None] ** 2 + 2 * (a * b)[:, None] * nm.cos(cands))
    rmin, rmax = rad.min(1), rad.max(1)
    # beta = 0 (mod 2 pi) inside the range gives the outer edge, pi the inner one
    k0 = np.ceil(lo / (2 * np.pi)) * 2 * np.pi
    rmax = np.where(k0 <= hi, a + b, rmax)
    kpi = np.ceil((lo - np.pi) / (2 * np.pi)) * 2 * np.pi + np.pi
    rmin = np.where(kpi <= hi, np.abs(a - b), rmin)
    return rmin, rmax


# -- fibers off the beta arm axis ---------------------------------------------
def fiber_xy(arr: RobotArrays, angles: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Positions ``(N, 2)`` of fibers given by their beta-arm-frame offsets.

    Parameters
    ----------
    arr : RobotArrays
        Robot parameters.
    angles : ndarray, shape (N, 2)
        ``[alpha, beta]`` (rad).
    offset : ndarray, shape (N, 2) or (2,)
        Fiber offset ``(x, y)`` (mm) in the beta-arm frame: ``x`` along the beta
        arm axis from the beta (elbow) axis, ``y`` 90 deg counter-clockwise from it.
        ``(beta_len, 0)`` is the fiber of :func:`fiber`.

    Returns
    -------
    ndarray, shape (N, 2)
    """
    ta, tb = arm_angles(arr, angles)
    off = np.broadcast_to(np.asarray(offset, float), ta.shape + (2,))
    return (
        arr.base
        + arr.alpha_len[:, None] * _unit(ta)
        + off[:, 0:1] * _unit(tb)
        + off[:, 1:2] * _perp(tb)
    )


def inverse_fiber(
    arr: RobotArrays, xy: np.ndarray, offset: np.ndarray, branch: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles that put an offset fiber on ``xy`` (the inverse of :func:`fiber_xy`).

    Parameters
    ----------
    arr : RobotArrays
        Robot parameters.
    xy : ndarray, shape (N, 2)
        Fiber targets (mm).
    offset : ndarray, shape (N, 2) or (2,)
        Fiber offsets in the beta-arm frame (mm); must not be ``(0, 0)``.
    branch : {+1, -1, None}
        ``+1``: virtual beta in ``[0, pi]``; ``-1``: in ``[-pi, 0]``; ``None``: the
        first of ``+1``, ``-1`` whose angles lie inside the joint limits.

    Returns
    -------
    angles : ndarray, shape (N, 2)
        ``[alpha, beta]`` (rad), alpha and beta shifted by whole turns into their
        limits where that is possible (:func:`wrap`); ``nan`` rows where ``ok`` is
        False.
    ok : ndarray of bool, shape (N,)
        Reachable (and, for ``branch=None``, by a branch inside the joint limits).

    See Also
    --------
    inverse_branches : both branches, for any rows.
    """
    return _one_branch(inverse_branches(arr, xy, offset), branch)
