"""Hexagonal focal-plane generator and the geometry presets of the field.

Lattice sites use axial coordinates ``(q, r)``; the site position is
``pitch * (q + r/2, r*sqrt(3)/2)`` rotated by ``rotation``. A hexagon of ``rings``
rings holds the ``3*rings*(rings+1) + 1`` sites with
``max(|q|, |r|, |q+r|) <= rings``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout.checks import check_start
from astrobot_mnf.layout.model import Capsule, Layout, Obstacle, Robot, min_base_distance
from astrobot_mnf.layout.parts import MAX_COORD_MM, MAX_LENGTH_MM


@dataclass(frozen=True)
class RobotGeometry:
    """Arm geometry shared by all robots of a generated grid (mm, degrees).

    Degrees here because this is user-facing configuration; ``to_robot`` converts.
    """

    alpha_len: float
    beta_len: float
    beta_collision: tuple[float, float, float]  # start, end, radius (mm from elbow)
    alpha_collision: tuple[float, float, float] | None = None
    alpha_limits: tuple[float, float] = (0.0, 360.0)
    beta_limits: tuple[float, float] = (0.0, 180.0)
    fold: tuple[float, float] = (0.0, 180.0)
    fiducial_radius: float = 1.5

    def to_robot(
        self, rid: int, x: float, y: float, orientation: float = 0.0, hole: str | None = None
    ) -> Robot:
        """A :class:`Robot` with this geometry at ``(x, y)``; ``orientation`` in rad."""
        rad = math.radians
        return Robot(
            id=rid,
            x=x,
            y=y,
            hole=hole,
            orientation=orientation,
            alpha_len=self.alpha_len,
            beta_len=self.beta_len,
            alpha_limits=(rad(self.alpha_limits[0]), rad(self.alpha_limits[1])),
            beta_limits=(rad(self.beta_limits[0]), rad(self.beta_limits[1])),
            fold=(rad(self.fold[0]), rad(self.fold[1])),
            beta_collision=Capsule(*self.beta_collision),
            alpha_collision=Capsule(*self.alpha_collision) if self.alpha_collision else None,
        )


#: Arm geometries of the instruments the presets imitate (see ``docs/layouts.md``).
GEOMETRIES: dict[str, RobotGeometry] = {
    # SDSS-V (Sayres et al. 2021): alpha 7.4 mm, fiber 15 mm from the beta axis,
    # beta collision segment 14.73 mm with a 2 mm buffer around it.
    "sdss-v": RobotGeometry(
        alpha_len=7.4, beta_len=15.0, beta_collision=(0.0, 14.73, 2.0), fiducial_radius=1.5
    ),
    # MOONS: second arm about twice the first, 4 mm wide beta arm (radius 2 mm).
    "moons": RobotGeometry(
        alpha_len=8.0, beta_len=17.0, beta_collision=(0.0, 17.0, 2.0), fiducial_radius=1.5
    ),
    # DESI: theta (alpha) and phi (beta) arms of 3 mm each, 10.4 mm pitch; the
    # ferrule holder modelled as a 1 mm capsule along the phi arm.
    "desi": RobotGeometry(
        alpha_len=3.0,
        beta_len=3.0,
        beta_collision=(0.0, 3.0, 1.0),
        alpha_limits=(0.0, 360.0),
        beta_limits=(0.0, 180.0),
        fold=(0.0, 180.0),
        fiducial_radius=1.0,
    ),
}

#: Nominal lattice pitch (mm) of each geometry.
PITCHES = {"sdss-v": 22.4, "moons": 25.0, "desi": 10.4}

#: The largest hexagon a grid is cut from: ``--rings`` at most, and the rings a
#: ``--diameter`` needs at its pitch (120 601 sites).
MAX_RINGS = 200


@dataclass(frozen=True)
class HexSpec:
    """Parameters of a hexagonal grid.

    Parameters
    ----------
    geometry : RobotGeometry
        Arm geometry of every robot.
    pitch : float
        Distance between neighbouring lattice sites (mm).
    rings : int or None
        Number of hexagonal rings around the centre site, at most
        :data:`MAX_RINGS`. Exactly one of ``rings`` and ``diameter`` is given.
    diameter : float or None
        Keep the sites within ``diameter/2`` of the centre (mm). Like ``rings``, it
        may need at most :data:`MAX_RINGS` rings at the ``pitch``.
    rotation : float
        Rotation of the lattice (deg).
    fiducial_every : int
        ``0`` for none; otherwise a fiducial replaces the robot at every site with
        ``q % k == r % k == 0`` except the centre (a sub-lattice of pitch ``k``).
    fiducial_sites : tuple of (q, r)
        Explicit lattice sites that hold a fiducial instead of a robot.
    outer_fiducials : int
        ``0`` for none; otherwise a fiducial on every ``k``-th site of the ring just
        outside the grid.
    clip_radius : float or None
        Drop sites farther than this from the centre (mm). The layout's field
        radius becomes ``clip_radius + alpha_len + beta_len``: the farthest fiber
        reach of the outermost robots, so that no folded robot crosses it.
    sector : tuple of float or None
        Keep only sites whose polar angle lies in ``[start, end)`` (deg), e.g. one
        DESI petal is a 36 degree sector.
    """

    geometry: RobotGeometry
    pitch: float
    rings: int | None = None
    diameter: float | None = None
    rotation: float = 0.0
    fiducial_every: int = 0
    fiducial_sites: tuple[tuple[int, int], ...] = field(default_factory=tuple)
    outer_fiducials: int = 0
    clip_radius: float | None = None
    sector: tuple[float, float] | None = None

    def __post_init__(self):
        if (self.rings is None) == (self.diameter is None):
            raise InputError("rings/diameter: give exactly one of them")
        if self.rings is not None and (not isinstance(self.rings, int) or self.rings < 0):
            raise InputError(f"rings: must be an integer >= 0, got {self.rings!r}")
        if self.rings is not None and self.rings > MAX_RINGS:
            raise InputError(f"rings: at most {MAX_RINGS} supported, got {self.rings!r}")
        for name in ("pitch", "diameter", "clip_radius"):
            v = getattr(self, name)
            number = isinstance(v, int | float) and not isinstance(v, bool)
            if v is not None and not (number and math.isfinite(v) and v > 0):
                raise InputError(f"{name}: must be a finite number > 0, got {v!r}")
        if self.diameter is not None and self.grid_rings > MAX_RINGS:
            # the same bound as --rings: the hexagon the diameter needs at this pitch
            largest = math.floor(2 * (MAX_RINGS - 1) * self.pitch * math.sqrt(3) / 2)
            need = f"{self.grid_rings}" if self.grid_rings < 10**6 else "more than a million"
            raise InputError(
                f"diameter: {self.diameter!r} mm needs {need} rings at a {self.pitch:g} mm "
                f"pitch; at most {MAX_RINGS} are supported (a diameter of at most "
                f"{largest} mm at this pitch)"
            )
        for name, v, limit in (
            ("pitch", self.pitch, MAX_LENGTH_MM),
            ("diameter", self.diameter, 2 * MAX_COORD_MM),
            ("clip_radius", self.clip_radius, MAX_COORD_MM),
        ):
            if v is not None and v > limit:
                raise InputError(f"{name}: {v:g} mm is out of range (at most {limit:g} mm)")
        if self.rings is not None and self.rings * self.pitch > MAX_COORD_MM:
            raise InputError(
                f"rings/pitch: {self.rings} rings at a {self.pitch:g} mm pitch reach "
                f"{self.rings * self.pitch:g} mm from the centre; robots must lie within "
                f"{MAX_COORD_MM:g} mm"
            )
        if not _is_finite_number(self.rotation):
            raise InputError(f"rotation: must be a finite number (deg), got {self.rotation!r}")
        if self.sector is not None:
            pair = isinstance(self.sector, tuple | list) and len(self.sector) == 2
            if not (pair and all(_is_finite_number(v) for v in self.sector)):
                raise InputError(
                    f"sector: must be two finite angles (start, end) in deg, got {self.sector!r}"
                )
        need = min_base_distance(self.geometry.alpha_len, self.geometry.alpha_len)
        if self.pitch < need:
            raise InputError(
                f"pitch: {self.pitch!r} mm is smaller than two alpha arms "
                f"({need:g} mm); bases would overlap"
            )
        for name in ("fiducial_every", "outer_fiducials"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0:
                raise InputError(f"{name}: must be an integer >= 0, got {v!r}")

    @property
    def grid_rings(self) -> int:
        """Rings of the hexagon the sites are taken from (``rings``, or enough to hold
        the ``diameter``)."""
        if self.rings is not None:
            return self.rings
        return int(math.ceil(self.diameter / 2 / (self.pitch * math.sqrt(3) / 2))) + 1


def _is_finite_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def hex_sites(rings: int) -> np.ndarray:
    """Axial coordinates ``(n, 2)`` of a hexagon of ``rings`` rings, sorted by radius."""
    q, r = np.meshgrid(np.arange(-rings, rings + 1), np.arange(-rings, rings + 1), indexing="ij")
    q, r = q.ravel(), r.ravel()
    keep = np.maximum(np.maximum(np.abs(q), np.abs(r)), np.abs(q + r)) <= rings
    qr = np.stack([q[keep], r[keep]], axis=1)
    ring = np.maximum(np.maximum(np.abs(qr[:, 0]), np.abs(qr[:, 1])), np.abs(qr.sum(1)))
    xy = axial_to_xy(qr, 1.0, 0.0)
    ang = np.mod(nm.arctan2(xy[:, 1], xy[:, 0]), 2 * np.pi)
    order = np.lexsort((ang, ring))
    return qr[order]


def axial_to_xy(qr: np.ndarray, pitch: float, rotation_deg: float) -> np.ndarray:
    """Positions (mm) of axial lattice sites."""
    x = pitch * (qr[:, 0] + 0.5 * qr[:, 1])
    y = pitch * (math.sqrt(3) / 2) * qr[:, 1]
    s, c = (float(v) for v in nm.sincos(math.radians(rotation_deg)))
    return np.stack([c * x - s * y, s * x + c * y], axis=1)


def generate_hex(spec: HexSpec, name: str = "", description: str = "") -> Layout:
    """Generate a hexagonal layout.

    Parameters
    ----------
    spec : HexSpec
        Grid parameters.
    name, description : str
        Stored in the layout.

    Returns
    -------
    Layout
        Robots numbered from 0 outwards; fiducials numbered separately.

    Raises
    ------
    InputError
        Bad parameters, no robot left, or folded robots that collide with each
        other, a fiducial or the boundary (see :mod:`astrobot_mnf.layout.checks`).
    """
    rings = spec.grid_rings
    qr = hex_sites(rings)
    xy = axial_to_xy(qr, spec.pitch, spec.rotation)
    rad = nm.hypot(xy[:, 0], xy[:, 1])
    keep = np.ones(len(qr), bool)
    limit = spec.diameter / 2 if spec.diameter is not None else None
    if spec.clip_radius is not None:
        limit = spec.clip_radius if limit is None else min(limit, spec.clip_radius)
    if limit is not None:
        keep &= rad <= limit + 1e-9
    if spec.sector is not None:
        ang = np.mod(np.degrees(nm.arctan2(xy[:, 1], xy[:, 0])), 360.0)
        lo, hi = np.mod(spec.sector[0], 360.0), np.mod(spec.sector[1], 360.0)
        keep &= ((ang >= lo) & (ang < hi)) if lo < hi else ((ang >= lo) | (ang < hi))
    is_fid = np.zeros(len(qr), bool)
    if spec.fiducial_every:
        k = spec.fiducial_every
        is_fid |= (qr[:, 0] % k == 0) & (qr[:, 1] % k == 0) & (rad > 0)
    if spec.fiducial_sites:
        wanted = {tuple(s) for s in spec.fiducial_sites}
        is_fid |= np.array([tuple(s) in wanted for s in qr.tolist()])

    geom = spec.geometry
    robots, fiducials = [], []
    for (q, r), (x, y), k, f in zip(qr.tolist(), xy.tolist(), keep, is_fid, strict=True):
        if not k:
            continue
        if f:
            fiducials.append(Obstacle.disc(len(fiducials), x, y, geom.fiducial_radius))
        else:
            robots.append(geom.to_robot(len(robots), x, y, hole=f"q{q}r{r}"))
    if spec.outer_fiducials:
        outer = hex_sites(rings + 1)
        ring = np.maximum(
            np.maximum(np.abs(outer[:, 0]), np.abs(outer[:, 1])), np.abs(outer.sum(1))
        )
        outer = outer[ring == rings + 1][:: spec.outer_fiducials]
        for x, y in axial_to_xy(outer, spec.pitch, spec.rotation).tolist():
            fiducials.append(Obstacle.disc(len(fiducials), x, y, geom.fiducial_radius))
    if not robots:
        raise InputError("the grid parameters leave no robot")
    field_radius = None
    if spec.clip_radius is not None:
        field_radius = spec.clip_radius + geom.alpha_len + geom.beta_len
    layout = Layout(
        robots=tuple(robots),
        obstacles=tuple(fiducials),
        field_radius=field_radius,
        name=name,
        description=description,
        pitch=spec.pitch,
    )
    # A pitch above the base rule can still fold robots into each other (or onto a
    # fiducial): such a grid is refused here, as every command refuses to plan on it.
    check_start(layout)
    return layout


#: The bundled presets: name -> (HexSpec, description). ``layouts/*.json`` are
#: written from these by ``scripts/make_layouts.py``.
PRESETS: dict[str, tuple[HexSpec, str]] = {
    "demo-19": (
        HexSpec(GEOMETRIES["sdss-v"], PITCHES["sdss-v"], rings=2, outer_fiducials=3),
        "19 robots with SDSS-V geometry and 6 outer fiducials, for quick runs and tests",
    ),
    "sdss-v-like": (
        HexSpec(
            GEOMETRIES["sdss-v"], PITCHES["sdss-v"], rings=13, fiducial_every=3, outer_fiducials=2
        ),
        "SDSS-V-like focal plane: 22.4 mm pitch, fiducials on a 3-pitch sub-lattice "
        "and every second site of the outer ring",
    ),
    "moons-like": (
        HexSpec(GEOMETRIES["moons"], PITCHES["moons"], rings=18),
        "MOONS-like: beta arm about twice the alpha arm (8 / 17 mm), 25 mm pitch",
    ),
    "desi-petal-like": (
        HexSpec(GEOMETRIES["desi"], PITCHES["desi"], diameter=772.0, sector=(0.0, 36.0)),
        "DESI-petal-like: one 36 degree petal of a 10.4 mm pitch grid, arms 3 mm each",
    ),
    "desi-5000": (
        HexSpec(GEOMETRIES["desi"], PITCHES["desi"], diameter=772.0, clip_radius=386.0),
        "DESI-scale full focal plane: 10.4 mm pitch, arms 3 mm each, about 5000 robots",
    ),
}


def preset_layout(name: str) -> Layout:
    """Generate the named preset (see :data:`PRESETS`)."""
    try:
        spec, desc = PRESETS[name]
    except KeyError:
        raise InputError(f"preset: unknown {name!r} (known: {', '.join(PRESETS)})") from None
    return generate_hex(spec, name=name, description=desc)
