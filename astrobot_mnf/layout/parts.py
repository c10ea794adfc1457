"""The parts of a robot: arms, joint limits, collision capsules, fibers.

Frozen, validated dataclasses; angles in radians, lengths in millimetres (see
``astrobot_mnf.layout.model`` for the conventions). :class:`~astrobot_mnf.layout.model.Layout`
assembles them and checks how they sit together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from astrobot_mnf.errors import LayoutError
from astrobot_mnf.layout.regions import JointRegion

TWO_PI = 2.0 * math.pi
#: Largest robot or obstacle coordinate (mm) from the focal-plane centre: 100 m, far
#: beyond any focal plane, and small enough that float64 positions keep
#: sub-nanometre resolution (at 1e308 mm a float's step is 1e292 mm).
MAX_COORD_MM = 1e5
#: Largest arm, capsule or fiber length (mm): 10 m.
MAX_LENGTH_MM = 1e4
#: Physically meaningful joint speeds (deg/s): a 1e-300 deg/s speed would report a
#: motion time of 300 digits, 1e300 deg/s one of zero.
SPEED_RANGE_DEG_S = (1e-3, 1e4)
#: The hardware limits a robot may carry (``Robot``): joint speeds and acceleration.
MOTION_LIMITS = ("speed_alpha_deg_s", "speed_beta_deg_s", "accel_deg_s2")


@dataclass(frozen=True)
class Capsule:
    """A collision capsule along an arm axis.

    Parameters
    ----------
    start, end : float
        Distance (mm) of the segment ends from the arm's joint, along the arm.
    radius : float
        Capsule radius (mm): half the arm width plus the collision buffer.
    """

    start: float
    end: float
    radius: float

    def __post_init__(self):
        _finite(self.start, "start")
        _finite(self.end, "end")
        _finite(self.radius, "radius")
        for name in ("start", "end", "radius"):
            _bounded(getattr(self, name), name, MAX_LENGTH_MM)
        if self.radius <= 0:
            raise LayoutError(f"radius: must be > 0, got {self.radius!r}")
        if self.end <= self.start:
            raise LayoutError(f"end: must be > start ({self.start!r}), got {self.end!r}")

    @property
    def length(self) -> float:
        """Length of the capsule's core segment (mm)."""
        return self.end - self.start


@dataclass(frozen=True)
class Robot:
    """One two-arm positioner.

    Parameters
    ----------
    id : int
        Unique robot id.
    x, y : float
        Base (alpha axis) position in the focal-plane frame (mm); at most
        :data:`MAX_COORD_MM` (1e5) in absolute value.
    alpha_len, beta_len : float
        Alpha arm length (base to elbow) and elbow-to-fiber distance (mm); at most
        :data:`MAX_LENGTH_MM` (1e4), as are capsule distances and fiber offsets.
    alpha_limits, beta_limits : tuple of float
        ``(min, max)`` joint ranges (rad). Alpha is measured from ``orientation``.
    fold : tuple of float
        The folded (lattice) configuration ``(alpha, beta)`` (rad).
    beta_collision : Capsule
        Collision capsule of the beta arm, distances from the elbow.
    alpha_collision : Capsule or None
        Collision capsule of the alpha arm, distances from the base; ``None``
        when the alpha arm stays inside the robot body and cannot collide.
    orientation : float
        Angle (rad) of the robot's alpha zero direction in the focal plane.
    hole : str or None
        Hole name on the focal plate, for the user's reference.
    offline : bool
        An offline robot never moves; it is a fixed obstacle at ``offline_angles``.
    offline_angles : tuple of float or None
        ``(alpha, beta)`` (rad) of an offline robot; ``None`` means ``fold``.
    fibers : tuple of (str, float, float)
        The fibers this robot carries, ``(name, x, y)`` with ``(x, y)`` the offset
        (mm) in the beta-arm frame (see the module docstring); names unique. Empty
        when the layout does not say (the fiber is then the point ``beta_len``
        along the beta axis).
    region : str or None
        The focal-plane region the robot belongs to (its spectrograph, petal or
        sector): calibration minimums per region (``assign --min-sky-per-region``)
        count the robots sharing a name. ``None``: no region.
    forbidden : tuple of JointRegion
        Regions of ``(alpha, beta)`` the robot must never enter
        (:mod:`astrobot_mnf.layout.regions`); the fold and the offline angles lie
        outside them.
    speed_alpha_deg_s, speed_beta_deg_s : float or None
        This robot's hardware joint speed limits (deg/s, from 1e-3 to 1e4:
        :data:`SPEED_RANGE_DEG_S`) for exported trajectories; ``None``: the run's
        (``RunConfig.joint_speeds_deg_s``). The plan itself is made at one speed.
    accel_deg_s2 : float or None
        This robot's joint acceleration limit (deg/s^2, > 0) for exported
        trajectories; ``None``: the run's (``--accel``, ``RunConfig.accel_deg_s2``).
    """

    id: int
    x: float
    y: float
    alpha_len: float
    beta_len: float
    alpha_limits: tuple[float, float]
    beta_limits: tuple[float, float]
    fold: tuple[float, float]
    beta_collision: Capsule
    alpha_collision: Capsule | None = None
    orientation: float = 0.0
    hole: str | None = None
    offline: bool = False
    offline_angles: tuple[float, float] | None = None
    fibers: tuple[tuple[str, float, float], ...] = ()
    region: str | None = None
    forbidden: tuple[JointRegion, ...] = ()
    speed_alpha_deg_s: float | None = None
    speed_beta_deg_s: float | None = None
    accel_deg_s2: float | None = None

    def __post_init__(self):
        _id(self.id)
        named = isinstance(self.region, str) and bool(self.region.strip())
        if self.region is not None and not named:
            raise LayoutError(f"region: must be a non-empty string or None, got {self.region!r}")
        for name in ("x", "y", "alpha_len", "beta_len", "orientation"):
            _finite(getattr(self, name), name)
        for name in ("x", "y"):
            _bounded(getattr(self, name), name, MAX_COORD_MM)
        for name in ("alpha_len", "beta_len"):
            if getattr(self, name) <= 0:
                raise LayoutError(f"{name}: must be > 0, got {getattr(self, name)!r}")
            _bounded(getattr(self, name), name, MAX_LENGTH_MM)
        for name in ("alpha_limits", "beta_limits"):
            lo, hi = _pair(getattr(self, name), name)
            if hi <= lo:
                raise LayoutError(f"{name}: empty range [{lo!r}, {hi!r}] rad (need min < max)")
            if hi - lo > TWO_PI + 1e-9:
                raise LayoutError(
                    f"{name}: range wider than 360 deg: [{math.degrees(lo):.6g}, "
                    f"{math.degrees(hi):.6g}] deg ([{lo:.6g}, {hi:.6g}] rad)"
                )
        for name in ("fold", "offline_angles"):
            value = getattr(self, name)
            if value is None:
                continue
            a, b = _pair(value, name)
            if not self.within_limits(a, b):
                raise LayoutError(f"{name}: ({a!r}, {b!r}) is outside the joint limits")
        object.__setattr__(self, "fibers", _check_fibers(self.fibers))
        self._check_forbidden()
        self._check_motion_limits()

    def _check_motion_limits(self) -> None:
        lo, hi = SPEED_RANGE_DEG_S
        for name in MOTION_LIMITS:
            value = getattr(self, name)
            if value is None:
                continue
            _finite(value, name)
            if name == "accel_deg_s2" and not value > 0:
                raise LayoutError(f"{name}: must be > 0 deg/s^2 (robot {self.id}), got {value!r}")
            if name != "accel_deg_s2" and not lo <= value <= hi:
                raise LayoutError(
                    f"{name}: must be from {lo:g} to {hi:g} deg/s (robot {self.id}), got {value!r}"
                )

    def _check_forbidden(self) -> None:
        if not isinstance(self.forbidden, tuple | list) or not all(
            isinstance(r, JointRegion) for r in self.forbidden
        ):
            raise LayoutError(
                f"forbidden: must be a sequence of JointRegion, got {self.forbidden!r}"
            )
        object.__setattr__(self, "forbidden", tuple(self.forbidden))
        for name in ("fold", "offline_angles"):
            value = getattr(self, name)
            for k, region in enumerate(self.forbidden if value is not None else ()):
                if region.contains(*value):
                    a, b = (math.degrees(v) for v in value)
                    raise LayoutError(
                        f"forbidden: {name} ({a:.6g}, {b:.6g}) deg lies inside forbidden region {k}"
                    )

    def fiber_offset(self, name: str) -> tuple[float, float] | None:
        """Beta-arm-frame offset ``(x, y)`` (mm) of fiber ``name``, or ``None``."""
        for fname, fx, fy in self.fibers:
            if fname == name:
                return fx, fy
        return None

    def within_limits(self, alpha: float, beta: float, tol: float = 1e-9) -> bool:
        """Whether ``(alpha, beta)`` (rad) lies inside the joint limits."""
        return (
            self.alpha_limits[0] - tol <= alpha <= self.alpha_limits[1] + tol
            and self.beta_limits[0] - tol <= beta <= self.beta_limits[1] + tol
        )

    @property
    def parked_angles(self) -> tuple[float, float]:
        """Where an offline robot stands: ``offline_angles`` or else ``fold``."""
        return self.offline_angles if self.offline_angles is not None else self.fold

    @property
    def reach(self) -> float:
        """Largest distance from the base of any collision-capsule point (mm)."""
        r = self.alpha_len + self.beta_collision.end + self.beta_collision.radius
        if self.alpha_collision is not None:
            r = max(r, self.alpha_collision.end + self.alpha_collision.radius)
        return r


def _id(value) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise LayoutError(f"id: must be an integer, got {value!r}")
    if not -(2**63) <= int(value) < 2**63:  # ids live in int64 arrays
        raise LayoutError(f"id: out of range, got {value!r}")


def _finite(value, name):
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise LayoutError(f"{name}: must be a number, got {value!r}")
    if not math.isfinite(value):
        raise LayoutError(f"{name}: must be finite, got {value!r}")


def _bounded(value, name: str, limit: float) -> None:
    """``|value| <= limit`` (mm): coordinates within :data:`MAX_COORD_MM` of the centre,
    lengths at most :data:`MAX_LENGTH_MM`."""
    if abs(value) > limit:
        raise LayoutError(
            f"{name}: {value:g} mm is out of range (at most {limit:g} mm in absolute value)"
        )


def _check_fibers(value) -> tuple[tuple[str, float, float], ...]:
    """Validate ``Robot.fibers`` and return it as a tuple of ``(name, x, y)``."""
    if not isinstance(value, tuple | list):
        raise LayoutError(f"fibers: must be a sequence of (name, x, y), got {value!r}")
    out, seen = [], set()
    for entry in value:
        if not isinstance(entry, tuple | list) or len(entry) != 3:
            raise LayoutError(f"fibers: each fiber must be (name, x, y), got {entry!r}")
        fname, fx, fy = entry
        if not isinstance(fname, str) or not fname.strip():
            raise LayoutError(f"fibers: a fiber name must be a non-empty string, got {fname!r}")
        if fname in seen:
            raise LayoutError(f"fibers: duplicate fiber name {fname!r}")
        seen.add(fname)
        _finite(fx, "fibers")
        _finite(fy, "fibers")
        _bounded(fx, "fibers", MAX_LENGTH_MM)
        _bounded(fy, "fibers", MAX_LENGTH_MM)
        if fx == 0 and fy == 0:
            raise LayoutError(
                f"fibers: fiber {fname!r} lies on the beta rotation axis (offset 0, 0)"
            )
        out.append((fname, float(fx), float(fy)))
    return tuple(out)


def _pair(value, name):
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise LayoutError(f"{name}: must be a pair (min, max), got {value!r}")
    for v in value:
        _finite(v, name)
    return value[0], value[1]
