"""Forbidden joint regions: convex sets of ``(alpha, beta)`` a robot must never enter.

A robot may carry regions of its own joint space that it is not allowed to enter
(``Robot.forbidden``): a configuration the arms could reach but the instrument forbids
(SDSS-V's "fiducial watch" rule, see ``docs/instruments.md``). Each region is an open
convex set, given either as half-planes ``a alpha + b beta < c`` (all of them hold
inside; one half-plane is the simplest region) or as a convex polygon of vertices
``(alpha, beta)``. Angles are radians here, degrees in the layout file.

A step of the planner is a straight segment in ``(alpha, beta)`` per robot and
verification interpolates joints linearly between samples, so whether a move enters a
region is decided exactly (up to rounding), by clipping the segment against the
region's half-planes (Liang-Barsky). :class:`RegionTable` holds every region of a
layout as flat arrays, so that the checks are vectorized over regions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.errors import LayoutError

#: Region kinds of the layout file, with the meaning of their rows (degrees).
KINDS = ("half_planes", "polygon")


@dataclass(frozen=True)
class JointRegion:
    """One forbidden region: an open convex set in ``(alpha, beta)`` (rad).

    Parameters
    ----------
    half_planes : tuple of (a, b, c)
        Rows of ``a alpha + b beta < c`` (``c`` in rad, ``a``, ``b`` pure numbers,
        not both 0); the region is where all of them hold.
    polygon : tuple of (alpha, beta)
        Vertices (rad) of a convex polygon, in either turning order (at least 3, no
        three consecutive ones on a line); the region is its interior.

    Exactly one of the two is given.
    """

    half_planes: tuple[tuple[float, float, float], ...] = ()
    polygon: tuple[tuple[float, float], ...] = ()

    def __post_init__(self):
        hp = tuple(tuple(float(v) for v in _row(r, 3, "half_planes")) for r in self.half_planes)
        pg = tuple(tuple(float(v) for v in _row(r, 2, "polygon")) for r in self.polygon)
        object.__setattr__(self, "half_planes", hp)
        object.__setattr__(self, "polygon", pg)
        if bool(hp) == bool(pg):
            raise LayoutError("forbidden: a region is either half_planes or a polygon (one)")
        for a, b, _ in hp:
            if a == 0 and b == 0:
                raise LayoutError("forbidden.half_planes: a row has a = b = 0 (no direction)")
        if pg:
            _check_convex(np.array(pg))

    def contains(self, alpha: float, beta: float) -> bool:
        """Whether ``(alpha, beta)`` (rad) lies inside (strictly: the region is open)."""
        return bool(_residual(self.planes, np.array([alpha, beta])).max() < 0)

    @property
    def planes(self) -> np.ndarray:
        """Half-planes ``n . (alpha, beta) < c`` with unit normals ``n``: ``(P, 3)``."""
        if self.half_planes:
            p = np.array(self.half_planes)
        else:
            v = np.array(self.polygon)
            e = np.roll(v, -1, axis=0) - v
            if _area2(v) < 0:  # clockwise: walk it counter-clockwise
                v, e = v[::-1], -e[::-1]
            # interior on the left of every edge: n = (e_y, -e_x) points outward
            n = np.stack([e[:, 1], -e[:, 0]], axis=1)
            p = np.column_stack([n, n[:, 0] * v[:, 0] + n[:, 1] * v[:, 1]])
        size = np.sqrt(p[:, 0] * p[:, 0] + p[:, 1] * p[:, 1])
        return p / size[:, None]

    def to_json(self) -> dict:
        """The layout-file form (degrees)."""
        if self.half_planes:
            return {"half_planes": [[a, b, _deg(c)] for a, b, c in self.half_planes]}
        return {"polygon": [[_deg(a), _deg(b)] for a, b in self.polygon]}


def regions_from_json(raw: Any, path: str) -> tuple[JointRegion, ...]:
    """Parse a robot's ``forbidden`` list (degrees) into regions; errors name ``path``."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise LayoutError(f"{path}: expected a list of regions, got {raw!r}")
    out = []
    for k, entry in enumerate(raw):
        where = f"{path}[{k}]"
        if not isinstance(entry, dict) or len(entry) != 1 or next(iter(entry)) not in KINDS:
            raise LayoutError(
                f'{where}: expected {{"half_planes": [[a, b, c], ...]}} or '
                f'{{"polygon": [[alpha, beta], ...]}} (deg), got {entry!r}'
            )
        kind, rows = next(iter(entry.items()))
        if not isinstance(rows, list) or not rows:
            raise LayoutError(f"{where}.{kind}: expected a non-empty list of rows, got {rows!r}")
        try:
            if kind == "half_planes":
                hp = [_row(r, 3, kind) for r in rows]
                out.append(
                    JointRegion(half_planes=tuple((a, b, math.radians(c)) for a, b, c in hp))
                )
            else:
                pg = [_row(r, 2, kind) for r in rows]
                out.append(JointRegion(polygon=tuple(tuple(map(math.radians, r)) for r in pg)))
        except LayoutError as exc:
            raise LayoutError(f"{where}.{exc.detail.split('.', 1)[-1]}") from None
    return tuple(out)


def regions_to_json(regions: tuple[JointRegion, ...]) -> list | None:
    """The ``forbidden`` value of a robot entry (``None`` without regions)."""
    return [r.to_json() for r in regions] if regions else None


@dataclass(frozen=True)
class RegionTable:
    """Every forbidden region of a layout as flat arrays.

    Attributes
    ----------
    robot : ndarray of int, shape (R,)
        Robot index of each region.
    number : ndarray of int, shape (R,)
        Position of the region in its robot's ``forbidden`` list.
    start : ndarray of int, shape (R,)
        First row of each region in ``planes`` (rows of a region are consecutive).
    planes : ndarray, shape (P, 3)
        Unit normal and offset ``(nx, ny, c)``: inside is ``n . q < c`` for every row.
    owner : ndarray of int, shape (P,)
        Region of each plane row.
    plane_robot : ndarray of int, shape (P,)
        Robot index of each plane row (``robot[owner]``).
    has : ndarray of bool, shape (N,)
        Robots with at least one region.
    """

    robot: np.ndarray
    number: np.ndarray
    start: np.ndarray
    planes: np.ndarray
    owner: np.ndarray
    plane_robot: np.ndarray
    has: np.ndarray

    @classmethod
    def of(cls, regions_per_robot) -> RegionTable:
        """The table of ``regions_per_robot`` (one tuple of regions per robot)."""
        robot, number, planes = [], [], []
        for i, regions in enumerate(regions_per_robot):
            for k, reg in enumerate(regions):
                robot.append(i)
                number.append(k)
                planes.append(reg.planes)
        sizes = np.array([len(p) for p in planes], dtype=np.intp)
        has = np.zeros(len(regions_per_robot), dtype=bool)
        rob = np.array(robot, dtype=np.intp)
        has[rob] = True
        owner = np.repeat(np.arange(len(sizes)), sizes)
        return cls(
            robot=rob,
            number=np.array(number, dtype=np.intp),
            start=np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.intp),
            planes=np.concatenate(planes) if planes else np.zeros((0, 3)),
            owner=owner,
            plane_robot=rob[owner],
            has=has,
        )

    def __len__(self) -> int:
        return len(self.robot)

    def depth(self, q: np.ndarray) -> np.ndarray:
        """Per region, ``max(n . q - c)`` over its rows at ``q`` ``(..., N, 2)``: ``< 0`` inside.

        For a point outside, a lower bound on its distance (rad) to the region.
        """
        if not len(self):
            return np.zeros(q.shape[:-2] + (0,))
        res = _residual(self.planes, q[..., self.plane_robot, :])
        return np.maximum.reduceat(res, self.start, axis=-1)

    def inside(self, q: np.ndarray) -> np.ndarray:
        """Per region, whether its robot's configuration in ``q`` ``(..., N, 2)`` is inside."""
        return self.depth(q) < 0

    def inside_rows(self, robots: np.ndarray, angles: np.ndarray) -> np.ndarray:
        """Per row, whether ``angles[k]`` ``(K, 2)`` lies in a region of ``robots[k]``."""
        out = np.zeros(len(robots), dtype=bool)
        for r in range(len(self)):  # once per region, vectorized over the rows
            rows = np.flatnonzero(robots == self.robot[r])
            if rows.size:
                res = _residual(self._rows(r), angles[rows][:, None, :])
                out[rows] |= res.max(axis=1) < 0
        return out

    def entry(self, q0: np.ndarray, q1: np.ndarray, grow=0.0) -> np.ndarray:
        """Per region, the first fraction ``t`` in [0, 1] of its robot's straight move
        ``q0 -> q1`` (``(..., N, 2)`` each) inside the region grown by ``grow`` (rad, per
        region or one number); ``inf`` where the move never enters it."""
        if not len(self):
            return np.zeros(q0.shape[:-2] + (0,))
        rob = self.plane_robot
        g = np.broadcast_to(grow, q0.shape[:-2] + (len(self),))[..., self.owner]
        return _entry(self.planes, self.start, q0[..., rob, :], q1[..., rob, :], g)

    def path_entry(self, i: int, samples: np.ndarray) -> np.ndarray:
        """First fraction inside a region of robot ``i`` of each step of ``samples``
        ``(S, 2)``: ``(S - 1,)``, ``inf`` for the steps that stay outside."""
        regions = np.flatnonzero(self.robot == i)
        out = np.full(max(len(samples) - 1, 0), np.inf)
        for r in regions.tolist():  # a robot has a handful of regions
            p = self._rows(r)
            q0 = np.broadcast_to(samples[:-1, None], (len(out), len(p), 2))
            q1 = np.broadcast_to(samples[1:, None], (len(out), len(p), 2))
            t = _entry(p, np.zeros(1, np.intp), q0, q1, np.zeros(q0.shape[:-1]))[:, 0]
            out = np.minimum(out, t)
        return out

    def _rows(self, r: int) -> np.ndarray:
        end = self.start[r + 1] if r + 1 < len(self) else len(self.planes)
        return self.planes[self.start[r] : end]


def _residual(planes: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``n . q - c`` of every plane row (last axis of the result) at ``q`` ``(..., P, 2)``."""
    return planes[:, 0] * q[..., 0] + planes[:, 1] * q[..., 1] - planes[:, 2]


def _entry(planes, start, q0, q1, grow) -> np.ndarray:
    """Liang-Barsky clipping of the moves ``q0 -> q1`` (``(..., P, 2)``, one per plane
    row) against the open regions ``n . q < c + grow`` whose rows begin at ``start``."""
    f0 = _residual(planes, q0) - grow
    d = q1 - q0
    df = planes[:, 0] * d[..., 0] + planes[:, 1] * d[..., 1]
    # inside at t: f0 + t df < 0 for every row of the region
    cut = -f0 / np.where(df != 0, df, 1.0)
    lower = np.where(df < 0, cut, np.where((df == 0) & (f0 >= 0), np.inf, -np.inf))
    upper = np.where(df > 0, cut, np.inf)
    t_lo = np.maximum(np.maximum.reduceat(lower, start, axis=-1), 0.0)
    t_hi = np.minimum(np.minimum.reduceat(upper, start, axis=-1), 1.0)
    return np.where(t_lo < t_hi, t_lo, np.inf)


def _row(value, size: int, kind: str) -> tuple:
    if not isinstance(value, list | tuple) or len(value) != size:
        what = "[a, b, c]" if size == 3 else "[alpha, beta]"
        raise LayoutError(f"forbidden.{kind}: each row must be {what}, got {value!r}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
            raise LayoutError(f"forbidden.{kind}: expected numbers, got {value!r}")
        if not math.isfinite(v):
            raise LayoutError(f"forbidden.{kind}: must be finite, got {value!r}")
    return tuple(value)


def _area2(v: np.ndarray) -> float:
    w = np.roll(v, -1, axis=0)
    return float(np.sum(v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]))


def _check_convex(v: np.ndarray) -> None:
    if len(v) < 3:
        raise LayoutError(f"forbidden.polygon: needs at least 3 vertices, got {len(v)}")
    e = np.roll(v, -1, axis=0) - v
    f = np.roll(e, -1, axis=0)
    turn = e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0]
    winding = np.sum(nm.arctan2(turn, e[:, 0] * f[:, 0] + e[:, 1] * f[:, 1]))
    if not ((turn > 0).all() or (turn < 0).all()) or abs(abs(winding) - 2 * math.pi) > 1e-6:
        raise LayoutError(
            "forbidden.polygon: not a strictly convex polygon (vertices must turn one way, "
            "no repeated or collinear vertices)"
        )


def _deg(v: float) -> float:
    return round(math.degrees(v), 9)
