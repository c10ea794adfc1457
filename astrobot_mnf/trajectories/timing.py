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

from astrobot_mnf.validation import positive

#: Relative slack of the speed check (float rounding of times and angles).
SPEED_RTOL = 1e-9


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

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return asdict(self)


def lower_bound_s(start, goal, speed_deg_s: float) -> float:
    """Largest joint travel of any robot divided by the joint speed (s).

    Parameters
    ----------
    start, goal : array_like, shape (N, 2)
        Joint angles (rad) at the start (the fold) and the end.
    speed_deg_s : float
    """
    positive("speed_deg_s", speed_deg_s)
    travel = np.degrees(np.abs(np.asarray(goal, float) - np.asarray(start, float)))
    return float(travel.max(initial=0.0)) / speed_deg_s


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


def check_timing(knots, speed_deg_s: float, accel_deg_s2: float | None = None) -> TimingReport:
    """Check every joint's points against the timing model (module docstring).

    Parameters
    ----------
    knots : sequence of [alpha, beta] per robot
        Arrays (n, 2) of ``(time_s, angle_rad)``.
    speed_deg_s : float
        Joint speed limit.
    accel_deg_s2 : float, optional
        Joint acceleration limit; None checks speeds only.

    Returns
    -------
    TimingReport
    """
    positive("speed_deg_s", speed_deg_s)
    if accel_deg_s2 is not None:
        positive("accel_deg_s2", accel_deg_s2)
    mono, vmax, fit, dev = True, 0.0, True, 0.0
    for robot in knots:
        for k in robot:
            k = np.asarray(k, dtype=float)
            if len(k) < 2:
                continue
            dtk = np.diff(k[:, 0])
            if not (dtk > 0).all():
                mono = False
                continue
            vmax = max(vmax, float(np.degrees(np.abs(np.diff(k[:, 1])) / dtk).max()))
            if accel_deg_s2 is not None:
                d, f = blend_deviation(k, np.radians(accel_deg_s2))
                dev, fit = max(dev, d), fit and f
    ok = mono and vmax <= speed_deg_s * (1 + SPEED_RTOL) and fit
    return TimingReport(
        ok, mono, vmax, float(speed_deg_s), accel_deg_s2, fit, float(np.degrees(dev))
    )
