"""The timing model of exported trajectories, and its checks.

Timing model. Each joint's points ``(angle, time)`` are executed by moving at
constant velocity from one point to the next (piecewise linear in time); before its
first point and after its last a joint is at rest. Checks (:func:`check_timing`):

- times strictly increase, the first is 0 and the last is the motion time;
- every segment's speed ``|d angle| / d time`` is within the joint speed limit;
- with an acceleration limit ``a`` (optional), the velocity change ``dv`` at a point
  is made at constant acceleration ``a`` during ``|dv| / a``, centred on the point
  (a parabolic blend; at the first and last point the joint's velocity outside the
  trajectory is 0). Blends must fit: on every segment the halves of its two blends
  together last at most the segment. A blend leaves the joint at most
  ``dv**2 / (8 a)`` from the piecewise-linear motion (:func:`blend_deviation`);
  exported trajectories with an acceleration limit are verified with that
  deviation added to the collision buffer (see ``docs/trajectories.md``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from astrobot_mnf.errors import InputError
from astrobot_mnf.validation import positive

#: Relative slack of the speed check (float rounding of times and angles).
SPEED_RTOL = 1e-9

#: Joint moves below this (rad) count as standing still.
STILL = 1e-12


@dataclass
class TimingReport:
    """Outcome of :func:`check_timing` over all joints (speeds in deg/s)."""

    ok: bool
    monotone: bool
    max_speed_deg_s: float
    speed_limit_deg_s: float
    accel_limit_deg_s2: float | None = None
    blends_fit: bool = True
    max_blend_deviation_deg: float = 0.0
    max_speed_fraction: float = 0.0

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return asdict(self)


def lower_bound_s(start, goal, speed_deg_s, accel_deg_s2=None) -> float:
    """The shortest motion time any trajectory can have: the slowest robot joint's (s).

    Each joint needs at least its travel at full speed (with an acceleration limit:
    the trapezoid, or the triangle of a short move, from rest to rest).

    Parameters
    ----------
    start, goal : array_like, shape (N, 2)
        Joint angles (rad) at the start (the fold) and the end.
    speed_deg_s : float or array_like, shape (N, 2)
        Joint speed limit(s), one for all or per robot and joint.
    accel_deg_s2 : float or array_like, shape (N,), optional
        Joint acceleration limit, one for all or per robot (``inf``: none).
    """
    n = np.shape(start)[0]
    v = joint_limits(speed_deg_s, n)
    travel = np.degrees(np.abs(np.asarray(goal, float) - np.asarray(start, float)))
    t = travel / v
    if accel_deg_s2 is not None:
        a = accel_limits(accel_deg_s2, n)[:, None]
        t = np.where(travel >= v * v / a, t + v / a, 2 * np.sqrt(travel / a))
    return float(t.max(initial=0.0))


def joint_limits(speed_deg_s, n: int) -> np.ndarray:
    """Speed limits as an (n, 2) array (deg/s), every one checked finite and > 0."""
    v = np.asarray(speed_deg_s, dtype=float)
    if v.ndim == 0:
        positive("speed_deg_s", float(v))
    elif not (np.isfinite(v).all() and (v > 0).all()):
        raise InputError("speed_deg_s: every joint speed must be a finite number > 0")
    try:
        return np.broadcast_to(v, (n, 2))
    except ValueError:
        raise InputError(f"speed_deg_s: expected one speed or ({n}, 2), got {v.shape}") from None


def accel_limits(accel_deg_s2, n: int) -> np.ndarray:
    """Acceleration limits as an (n,) array (deg/s^2), each > 0 (``inf``: no limit)."""
    a = np.asarray(accel_deg_s2, dtype=float)
    if a.ndim == 0:
        positive("accel_deg_s2", float(a))
    elif not (a > 0).all() or np.isnan(a).any():
        raise InputError("accel_deg_s2: every acceleration limit must be a number > 0")
    try:
        return np.broadcast_to(a, (n,))
    except ValueError:
        raise InputError(f"accel_deg_s2: expected one limit or ({n},), got {a.shape}") from None


def robot_limits(layout, speeds_deg_s, accel_deg_s2: float | None):
    """Each robot's joint speed and acceleration limits: its own, else the run's.

    Parameters
    ----------
    layout : Layout
        Its robots' ``speed_alpha_deg_s``, ``speed_beta_deg_s`` and ``accel_deg_s2``
        override the run's values where given.
    speeds_deg_s : (float, float)
        The run's (alpha, beta) speed limits (``RunConfig.joint_speeds_deg_s``).
    accel_deg_s2 : float or None
        The run's acceleration limit; ``None``: none.

    Returns
    -------
    speeds : ndarray, shape (N, 2)
        Deg/s.
    accel : float, ndarray of shape (N,) or None
        The run's value unchanged when no robot has its own (so that a layout without
        limits times its trajectories exactly as before); else per robot, ``inf``
        where there is none.
    """
    arr = layout.arrays
    own = ~np.isnan(arr.joint_speeds)
    speeds = joint_limits(speeds_deg_s, layout.n_robots)
    if own.any():
        speeds = np.where(own, arr.joint_speeds, speeds)
    own_a = ~np.isnan(arr.accel)
    if not own_a.any():
        return speeds, accel_deg_s2
    run = np.inf if accel_deg_s2 is None else float(accel_deg_s2)
    return speeds, np.where(own_a, arr.accel, run)


def abs_steps(grid: np.ndarray) -> np.ndarray:
    """``|grid[k+1] - grid[k]|`` with a single temporary of the field's size (a
    5000-robot field is 30 MB per copy)."""
    d = np.diff(grid, axis=0)
    return np.abs(d, out=d)


def moving_steps(grid: np.ndarray) -> np.ndarray:
    """(K-1, N): whether each robot moves in each step of ``grid`` (K, N, 2) (one
    temporary of the field's size)."""
    return (abs_steps(grid) > STILL).any(axis=2)


def grid_times(
    grid: np.ndarray, dt: float, speed_deg_s, plan_speed_deg_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Times of a sampled field on one common clock, every joint within its limit.

    A plan moves every joint at most one step per ``dt``, so ``k * dt`` is its time
    when the hardware limits are the plan's speed. Otherwise each sample takes the
    time its slowest joint needs at its own limit (``max |d angle| / speed`` over
    all robots and joints): every robot keeps its path and the robots keep their
    relative timing, so what was collision-free stays collision-free. Samples in
    which nothing moves are dropped.

    Parameters
    ----------
    grid : ndarray, shape (K, N, 2)
        Angles (rad).
    dt : float
        Seconds per step of the plan.
    speed_deg_s : float or array_like, shape (N, 2)
        Hardware joint speed limits.
    plan_speed_deg_s : float
        The speed the plan was made at (one step per ``dt``): limits all equal to it
        give ``k * dt``, every sample kept.

    Returns
    -------
    times : ndarray, shape (M,)
    keep : ndarray of int, shape (M,)
        The samples of ``grid`` those times belong to.
    """
    limits = joint_limits(speed_deg_s, grid.shape[1])
    if len(grid) < 2 or (limits == plan_speed_deg_s).all():
        return np.arange(len(grid)) * dt, np.arange(len(grid))
    d = abs_steps(grid)
    if d.max(initial=0.0) == 0:
        return np.arange(len(grid)) * dt, np.arange(len(grid))
    d /= np.radians(limits)
    need = d.max(axis=(1, 2))  # (K-1,)
    keep = np.r_[0, np.flatnonzero(need > 0) + 1]
    return np.r_[0.0, np.cumsum(need[keep[1:] - 1])], keep


def _velocities(k: np.ndarray) -> np.ndarray:
    """Segment velocities of one joint's (time, angle) rows, padded with 0 at the ends."""
    v = np.diff(k[:, 1]) / np.diff(k[:, 0])
    return np.r_[0.0, v, 0.0]


def blend_deviation(k: np.ndarray, accel: float) -> tuple[float, bool]:
    """Largest blend deviation (angle units) of one joint, and whether its blends fit.

    ``k`` is (n, 2) rows ``(time, angle)``; ``accel`` in angle units per s^2.
    """
    v = _velocities(k)
    dv = np.abs(np.diff(v))  # one per point
    half = dv / (2 * accel)
    fit = bool((half[:-1] + half[1:] <= np.diff(k[:, 0]) * (1 + SPEED_RTOL)).all())
    return float((dv**2).max(initial=0.0) / (8 * accel)), fit


def check_timing(knots, speed_deg_s, accel_deg_s2=None) -> TimingReport:
    """Check every joint's points against the timing model (module docstring).

    Parameters
    ----------
    knots : sequence of [alpha, beta] per robot
        Arrays (n, 2) of ``(time_s, angle_rad)``.
    speed_deg_s : float or array_like, shape (N, 2)
        Joint speed limit, one for all or per robot (of ``knots``) and joint.
    accel_deg_s2 : float or array_like, shape (N,), optional
        Joint acceleration limit, one for all or per robot (``inf``: none for that
        robot); None checks speeds only.

    Returns
    -------
    TimingReport
        ``speed_limit_deg_s`` is the largest limit; ``max_speed_fraction`` the largest
        speed of any joint as a fraction of its own limit (at most 1 when ``ok``);
        ``accel_limit_deg_s2`` the smallest acceleration limit.
    """
    limits = joint_limits(speed_deg_s, len(knots))
    acc = None if accel_deg_s2 is None else accel_limits(accel_deg_s2, len(knots))
    mono, vmax, frac, fit, dev = True, 0.0, 0.0, True, 0.0
    for i, (robot, lim) in enumerate(zip(knots, limits, strict=True)):
        for k, limit in zip(robot, lim, strict=True):
            k = np.asarray(k, dtype=float)
            if len(k) < 2:
                continue
            dtk = np.diff(k[:, 0])
            if not (dtk > 0).all():
                mono = False
                continue
            v = float(np.degrees(np.abs(np.diff(k[:, 1])) / dtk).max())
            vmax, frac = max(vmax, v), max(frac, v / limit)
            if acc is not None:
                d, f = blend_deviation(k, np.radians(acc[i]))
                dev, fit = max(dev, d), fit and f
    ok = mono and frac <= 1 + SPEED_RTOL and fit
    top = float(limits.max(initial=0.0))
    a_min = _smallest(accel_deg_s2)
    return TimingReport(ok, mono, vmax, top, a_min, fit, float(np.degrees(dev)), float(frac))


def within_speed_limits(report: TimingReport) -> bool:
    """Times monotone and no joint of any robot faster than its own speed limit."""
    return bool(report.monotone and report.max_speed_fraction <= 1 + SPEED_RTOL)


def _smallest(accel_deg_s2) -> float | None:
    """The report's acceleration limit: the one given, or the smallest finite one."""
    if accel_deg_s2 is None or np.ndim(accel_deg_s2) == 0:
        return accel_deg_s2
    a = np.asarray(accel_deg_s2, dtype=float)
    return float(a.min()) if np.isfinite(a).any() else None
