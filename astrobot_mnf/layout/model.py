"""Immutable, validated description of a focal plane: robots, obstacles, boundary.

All lengths are in millimetres and all angles in **radians** inside this module;
the JSON format (``astrobot_mnf.layout.io``) stores degrees and converts at the
boundary.

Conventions
-----------
A robot's alpha joint sits at its base ``(x, y)``. The alpha arm points along the
world angle ``orientation + alpha``; the beta arm points along
``orientation + alpha + beta``. The fiber sits on the beta-arm axis at distance
``beta_len`` from the elbow. Collision capsules are segments along an arm axis,
given by their start and end distance from that arm's joint, plus a radius.

A robot may also name the fibers it carries (``Robot.fibers``): each is an
``(x, y)`` offset in the *beta-arm frame* (origin on the beta axis, x along the
beta arm axis, y 90 deg counter-clockwise from it), like the ``metX/metY``,
``apX/apY``, ``bossX/bossY`` columns of the SDSS-V positioner table. A fiber at
``(x, y)`` lies at distance ``hypot(x, y)`` from the elbow, at the angle
``atan2(y, x)`` from the beta arm axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.errors import LayoutError
from astrobot_mnf.layout.obstacles import CapsuleTable, Obstacle
from astrobot_mnf.layout.parts import TWO_PI, Capsule, Robot, _finite  # noqa: F401
from astrobot_mnf.layout.regions import JointRegion, RegionTable
from astrobot_mnf.spatial import close_pairs, nearest_distance

__all__ = [
    "Capsule",
    "JointRegion",
    "Layout",
    "Obstacle",
    "Robot",
    "RobotArrays",
    "min_base_distance",
]


@dataclass(frozen=True)
class RobotArrays:
    """Per-robot parameters as numpy arrays, indexed like ``Layout.robots``.

    Built once per layout (``Layout.arrays``) so that kinematics and collision
    code can vectorize over robots without touching Python objects.
    """

    ids: np.ndarray  # (N,) int
    base: np.ndarray  # (N, 2) mm
    orientation: np.ndarray  # (N,) rad
    alpha_len: np.ndarray  # (N,)
    beta_len: np.ndarray  # (N,)
    alpha_limits: np.ndarray  # (N, 2) rad
    beta_limits: np.ndarray  # (N, 2) rad
    fold: np.ndarray  # (N, 2) rad
    beta_capsule: np.ndarray  # (N, 3): start, end, radius
    alpha_capsule: np.ndarray  # (N, 3); rows of robots without one are nan
    has_alpha_capsule: np.ndarray  # (N,) bool
    offline: np.ndarray  # (N,) bool
    parked: np.ndarray  # (N, 2) rad: fold, or offline_angles for offline robots
    joint_speeds: np.ndarray  # (N, 2) deg/s: the robot's own limits; nan: the run's
    accel: np.ndarray  # (N,) deg/s^2: the robot's own limit; nan: the run's

    @property
    def limits(self) -> np.ndarray:
        """Joint limits as an ``(N, 2, 2)`` array: ``[robot, joint, min/max]``."""
        return np.stack([self.alpha_limits, self.beta_limits], axis=1)


@dataclass(frozen=True)
class Layout:
    """A validated focal-plane layout.

    Parameters
    ----------
    robots : tuple of Robot
        At least one robot; ids unique; bases may not overlap.
    obstacles : tuple of Obstacle
        Fixed obstacles (fiducials, GFA cameras, ...; see
        :mod:`astrobot_mnf.layout.obstacles`); ids unique.
    field_radius : float or None
        Radius (mm) of the circular field boundary around the origin, if any.
    name, description : str
        Free text for humans.
    pitch : float or None
        Nominal lattice pitch (mm), when the layout came from a grid.
    science_fibers : tuple of str or None
        The named fibers that observe catalog targets (science, sky and standard
        targets alike): SDSS-V's ``boss`` and ``apogee``, not ``metrology``.
        ``None``: every fiber is a science fiber (layouts that name none).
    plate_scale : float or None
        Focal-plane scale (mm per arcsec) of the tangent plane at the field centre,
        for catalogs given in RA/Dec (:mod:`astrobot_mnf.assignment.sky`).
    distortion : tuple of float
        Radial distortion ``(k1, k2, ...)``: a point at tangent-plane radius ``r``
        (mm, after the plate scale) lies at ``r (1 + k1 r^2 + k2 r^4 + ...)``.

    Notes
    -----
    Two robot bases *overlap* when they are closer than the sum of their alpha arms
    (:func:`min_base_distance`: the alpha arm turns inside the robot body, so no
    real plate can have that); ``layout hex`` applies the same rule to its pitch. A
    robot base overlaps an obstacle when it lies within one of the obstacle's
    capsules grown by the robot's alpha length. Whether the folded robots collide
    (which depends on the collision buffer of a run) is checked by
    :mod:`astrobot_mnf.layout.checks`.
    """

    robots: tuple[Robot, ...]
    obstacles: tuple[Obstacle, ...] = ()
    field_radius: float | None = None
    name: str = ""
    description: str = ""
    pitch: float | None = None
    science_fibers: tuple[str, ...] | None = None
    plate_scale: float | None = None
    distortion: tuple[float, ...] = ()
    _index: dict = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "robots", tuple(self.robots))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        if not self.robots:
            raise LayoutError("robots: the layout has no robots")
        if self.field_radius is not None:
            _finite(self.field_radius, "field_radius")
            if self.field_radius <= 0:
                raise LayoutError(f"field_radius: must be > 0, got {self.field_radius!r}")
        if self.pitch is not None:
            _finite(self.pitch, "pitch")
            if self.pitch <= 0:
                raise LayoutError(f"pitch: must be > 0, got {self.pitch!r}")
        self._check_sky_keys()
        index: dict[int, int] = {}
        for k, r in enumerate(self.robots):
            if r.id in index:
                raise LayoutError(f"robots[{k}].id: duplicate robot id {r.id}")
            index[int(r.id)] = k
        object.__setattr__(self, "_index", index)
        seen: set[int] = set()
        for k, o in enumerate(self.obstacles):
            if not isinstance(o, Obstacle):
                raise LayoutError(f"obstacles[{k}]: expected an Obstacle, got {type(o).__name__}")
            if o.id in seen:
                raise LayoutError(f"obstacles[{k}].id: duplicate obstacle id {o.id}")
            seen.add(o.id)
        self._check_overlaps()

    def _check_sky_keys(self):
        """Science fibers the robots carry; a positive plate scale; finite distortion."""
        if self.science_fibers is not None:
            object.__setattr__(self, "science_fibers", tuple(self.science_fibers))
            known = self.fiber_names
            for name in self.science_fibers:
                if not isinstance(name, str) or name not in known:
                    have = ", ".join(known) or "none"
                    raise LayoutError(
                        f"science_fibers: {name!r} is not a fiber of any robot (fibers: {have})"
                    )
        if self.plate_scale is not None:
            _finite(self.plate_scale, "plate_scale")
            if self.plate_scale <= 0:
                raise LayoutError(f"plate_scale: must be > 0 mm/arcsec, got {self.plate_scale!r}")
        object.__setattr__(self, "distortion", tuple(self.distortion))
        for k in self.distortion:
            _finite(k, "distortion")

    def is_science_fiber(self, name: str) -> bool:
        """Whether fiber ``name`` may observe catalog targets (``""``: the default tip)."""
        return self.science_fibers is None or name == "" or name in self.science_fibers

    @cached_property
    def regions(self) -> np.ndarray:
        """Per robot (``robots`` order): its region name, ``""`` for none (object array)."""
        return np.array([r.region or "" for r in self.robots], dtype=object)

    def _check_overlaps(self):
        arr = self.arrays
        if len(self.robots) > 1:
            reach = float(min_base_distance(arr.alpha_len.max(), arr.alpha_len.max()))
            for i, j in close_pairs(arr.base, reach).tolist():
                d = float(nm.hypot(*(arr.base[i] - arr.base[j])))
                need = min_base_distance(arr.alpha_len[i], arr.alpha_len[j])
                if d < need:
                    raise LayoutError(
                        f"robots[{j}]: base ({arr.base[j][0]:g}, {arr.base[j][1]:g}) overlaps "
                        f"robot {arr.ids[i]} at distance {d:.4g} mm (bases need at least "
                        f"{need:.4g} mm, the sum of their alpha arms)"
                    )
        caps = self.obstacle_capsules
        pairs, dist = caps.near(arr.base, arr.alpha_len)
        if len(pairs):
            (i, k), d = pairs[0], float(dist[0])
            o = self.obstacles[caps.owner[k]]
            raise LayoutError(f"robots[{i}]: base overlaps {o.kind} {o.id} at distance {d:.4g} mm")

    # -- lookup --------------------------------------------------------------
    def index_of(self, robot_id: int) -> int:
        """Position of robot ``robot_id`` in ``robots`` (and in every per-robot array).

        Raises
        ------
        KeyError
            If no robot has that id.
        """
        return self._index[int(robot_id)]

    def has_robot(self, robot_id: int) -> bool:
        """Whether a robot with this id exists."""
        return int(robot_id) in self._index

    @property
    def n_robots(self) -> int:
        """Number of robots, offline ones included."""
        return len(self.robots)

    @cached_property
    def arrays(self) -> RobotArrays:
        """Per-robot parameters as numpy arrays (computed once)."""
        rs = self.robots
        nan3 = (np.nan, np.nan, np.nan)

        def cap(c):
            return (c.start, c.end, c.radius) if c is not None else nan3

        return RobotArrays(
            ids=np.array([r.id for r in rs], dtype=np.int64),
            base=np.array([(r.x, r.y) for r in rs], dtype=float),
            orientation=np.array([r.orientation for r in rs], dtype=float),
            alpha_len=np.array([r.alpha_len for r in rs], dtype=float),
            beta_len=np.array([r.beta_len for r in rs], dtype=float),
            alpha_limits=np.array([r.alpha_limits for r in rs], dtype=float),
            beta_limits=np.array([r.beta_limits for r in rs], dtype=float),
            fold=np.array([r.fold for r in rs], dtype=float),
            beta_capsule=np.array([cap(r.beta_collision) for r in rs], dtype=float),
            alpha_capsule=np.array([cap(r.alpha_collision) for r in rs], dtype=float),
            has_alpha_capsule=np.array([r.alpha_collision is not None for r in rs]),
            offline=np.array([r.offline for r in rs], dtype=bool),
            parked=np.array([r.parked_angles for r in rs], dtype=float),
            joint_speeds=np.array(
                [(r.speed_alpha_deg_s, r.speed_beta_deg_s) for r in rs], dtype=float
            ).reshape(-1, 2),
            accel=np.array([r.accel_deg_s2 for r in rs], dtype=float),
        )

    @cached_property
    def obstacle_capsules(self) -> CapsuleTable:
        """Every obstacle capsule as arrays (computed once)."""
        return CapsuleTable.of(self.obstacles)

    @cached_property
    def joint_regions(self) -> RegionTable:
        """Every robot's forbidden joint regions as arrays (computed once; may be empty)."""
        return RegionTable.of([r.forbidden for r in self.robots])

    @property
    def obstacle_kinds(self) -> dict[str, int]:
        """Number of obstacles of each kind (``{"fiducial": 60, "gfa": 6}``), sorted."""
        kinds = [o.kind for o in self.obstacles]
        return {k: kinds.count(k) for k in sorted(set(kinds))}

    @cached_property
    def fiber_names(self) -> tuple[str, ...]:
        """Names of the fibers any robot carries, sorted."""
        return tuple(sorted({f[0] for r in self.robots for f in r.fibers}))

    def fiber_offsets(self, name: str) -> np.ndarray:
        """Offsets ``(N, 2)`` (mm, beta-arm frame) of fiber ``name`` on every robot.

        Rows of robots that do not carry that fiber are ``nan``.
        """
        out = np.full((self.n_robots, 2), np.nan)
        for k, r in enumerate(self.robots):
            off = r.fiber_offset(name)
            if off is not None:
                out[k] = off
        return out

    def estimated_pitch(self) -> float:
        """The nominal pitch, or the median nearest-neighbour base distance (mm)."""
        if self.pitch is not None:
            return self.pitch
        if self.n_robots < 2:
            return float("nan")
        return float(np.median(nearest_distance(self.arrays.base)))


def min_base_distance(alpha_i: float, alpha_j: float) -> float:
    """Least distance (mm) between two robot bases: the sum of their alpha arms.

    The one pitch rule of the package: the layout loader rejects closer bases and
    ``layout hex`` rejects a smaller pitch.
    """
    return float(alpha_i) + float(alpha_j)
