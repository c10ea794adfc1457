"""Static obstacles: fiducials, GFA cameras and anything else fixed on the plate.

Every static obstacle is a union of *capsules* -- the points within ``radius`` of a
segment ``(x0, y0)-(x1, y1)`` -- and a disc is a capsule of zero length. The
collision engine knows capsules only: it measures a robot's arm capsules against
the rows of :attr:`Obstacle.capsules`, with one kernel for every shape.

A *shape* is how a layout file writes an obstacle. :data:`SHAPES` maps each shape
name to its parameters and to the capsules it stands for; adding a shape means
adding one :class:`Shape` entry here (the loader, the writer, the collision
engine, the checker of record, the plots and the reports follow from the
capsules). Shapes today:

- ``disc``: ``x, y, radius`` (a fiducial fiber seen from above);
- ``segment``: ``x, y, x2, y2, radius`` (a GFA camera edge with its buffer).

The ``kind`` of an obstacle (``fiducial``, ``gfa``, ...) is a label for people:
messages, reports and plots name it, the planner does not read it.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.errors import LayoutError
from astrobot_mnf.layout.parts import MAX_COORD_MM, MAX_LENGTH_MM, _bounded, _finite, _id
from astrobot_mnf.segments import point_segment
from astrobot_mnf.spatial import cross_pairs

#: Columns of a capsule row: segment ends and radius (mm).
CAPSULE_COLUMNS = ("x0", "y0", "x1", "y1", "radius")
_KIND = re.compile(r"^[a-z][a-z0-9_-]{0,31}$")


@dataclass(frozen=True)
class Shape:
    """One way of writing an obstacle: its parameters and the capsules it covers.

    Parameters
    ----------
    name : str
        The ``shape`` value in a layout file.
    keys : tuple of str
        Its numeric parameters (mm), all required.
    capsules : callable
        ``capsules(params) -> tuple of (x0, y0, x1, y1, radius)`` from the
        parameter mapping; every radius must come out > 0.
    """

    name: str
    keys: tuple[str, ...]
    capsules: Callable[[dict[str, float]], tuple[tuple[float, ...], ...]]


def _disc(p: dict[str, float]) -> tuple[tuple[float, ...], ...]:
    return ((p["x"], p["y"], p["x"], p["y"], p["radius"]),)


def _segment(p: dict[str, float]) -> tuple[tuple[float, ...], ...]:
    return ((p["x"], p["y"], p["x2"], p["y2"], p["radius"]),)


#: The shapes a layout may use, by name (see the module docstring).
SHAPES: dict[str, Shape] = {
    "disc": Shape("disc", ("x", "y", "radius"), _disc),
    "segment": Shape("segment", ("x", "y", "x2", "y2", "radius"), _segment),
}


@dataclass(frozen=True)
class Obstacle:
    """A fixed obstacle in the focal plane.

    Parameters
    ----------
    id : int
        Unique obstacle id.
    shape : str
        A key of :data:`SHAPES`.
    params : tuple of (str, float)
        The shape's parameters (mm), in any order; stored sorted.
    kind : str
        What it is, for people: ``fiducial``, ``gfa``, ... (lower case letters,
        digits, ``_`` and ``-``).

    Use :meth:`disc` and :meth:`segment` to build the two common shapes.
    """

    id: int
    shape: str
    params: tuple[tuple[str, float], ...]
    kind: str = "fiducial"

    def __post_init__(self):
        _id(self.id)
        if not isinstance(self.shape, str) or self.shape not in SHAPES:
            raise LayoutError(f"shape: expected one of {sorted(SHAPES)}, got {self.shape!r}")
        if not isinstance(self.kind, str) or not _KIND.match(self.kind):
            raise LayoutError(
                f"kind: expected a short lower-case word (a-z, 0-9, _, -), got {self.kind!r}"
            )
        spec = SHAPES[self.shape]
        try:
            given = dict(self.params)
        except (TypeError, ValueError):
            raise LayoutError(
                f"params: expected (name, value) pairs, got {self.params!r}"
            ) from None
        missing = [k for k in spec.keys if k not in given]
        extra = sorted(set(given) - set(spec.keys))
        if missing:
            raise LayoutError(
                f"{missing[0]}: missing (a {self.shape} needs {', '.join(spec.keys)})"
            )
        if extra:
            raise LayoutError(f"{extra[0]}: not a parameter of a {self.shape}")
        for key, value in given.items():  # beyond any focal plane: a unit or typing error
            _finite(value, key)
            _bounded(value, key, MAX_LENGTH_MM if key == "radius" else MAX_COORD_MM)
        clean = tuple(sorted((k, float(v)) for k, v in given.items()))
        object.__setattr__(self, "params", clean)
        for row in self.capsules:
            if not row[4] > 0:
                raise LayoutError(f"radius: must be > 0, got {row[4]!r}")

    @classmethod
    def disc(cls, id: int, x: float, y: float, radius: float, kind: str = "fiducial") -> Obstacle:
        """A disc of ``radius`` (mm) centred at ``(x, y)``."""
        return cls(id, "disc", (("x", x), ("y", y), ("radius", radius)), kind)

    @classmethod
    def segment(
        cls, id: int, p0: tuple[float, float], p1: tuple[float, float], radius: float,
        kind: str = "gfa",
    ) -> Obstacle:  # fmt: skip
        """The capsule of ``radius`` (mm) around the segment ``p0``-``p1``."""
        params = (("x", p0[0]), ("y", p0[1]), ("x2", p1[0]), ("y2", p1[1]), ("radius", radius))
        return cls(id, "segment", params, kind)

    def param(self, key: str) -> float:
        """The value of parameter ``key``."""
        return dict(self.params)[key]

    @cached_property
    def capsules(self) -> tuple[tuple[float, ...], ...]:
        """The capsules ``(x0, y0, x1, y1, radius)`` (mm) this obstacle covers."""
        return tuple(
            tuple(float(v) for v in row) for row in SHAPES[self.shape].capsules(dict(self.params))
        )

    def to_json(self) -> dict[str, Any]:
        """The layout-file entry of this obstacle."""
        out: dict[str, Any] = {"id": int(self.id), "kind": self.kind, "shape": self.shape}
        for key in SHAPES[self.shape].keys:
            out[key] = self.param(key)
        return out


def obstacle_from_json(raw: Any, path: str) -> Obstacle:
    """Parse one layout-file obstacle entry; errors name ``path`` and the bad value.

    ``shape`` defaults to ``disc`` and ``kind`` to ``fiducial``, so the entries of
    a layout file's older ``fiducials`` list read as they are.
    """
    if not isinstance(raw, dict):
        raise LayoutError(f"{path}: expected an object, got {type(raw).__name__}")
    shape = raw.get("shape", "disc")
    if not isinstance(shape, str) or shape not in SHAPES:
        raise LayoutError(f"{path}.shape: expected one of {sorted(SHAPES)}, got {shape!r}")
    allowed = {"id", "kind", "shape", *SHAPES[shape].keys}
    for key in raw:
        if key not in allowed:
            raise LayoutError(
                f"{path}.{key}: unknown key for a {shape} (expected {sorted(allowed)})"
            )
    for key in ("id", *SHAPES[shape].keys):
        if key not in raw:
            raise LayoutError(f"{path}.{key}: missing")
    oid = raw["id"]
    if isinstance(oid, bool) or not isinstance(oid, int):
        raise LayoutError(f"{path}.id: expected an integer, got {oid!r}")
    params = tuple((k, raw[k]) for k in SHAPES[shape].keys)
    try:
        return Obstacle(oid, shape, params, raw.get("kind", "fiducial"))
    except LayoutError as exc:
        raise LayoutError(f"{path}.{exc.detail}") from None


@dataclass(frozen=True)
class CapsuleTable:
    """Every capsule of a layout's obstacles as arrays (built once per layout).

    Attributes
    ----------
    seg : ndarray, shape (K, 2, 2)
        Segment ends ``[row, end, xy]`` (mm); both ends equal for a disc.
    radius : ndarray, shape (K,)
        Radii (mm).
    owner : ndarray of int, shape (K,)
        Index into ``Layout.obstacles`` of the obstacle each row belongs to.
    """

    seg: np.ndarray
    radius: np.ndarray
    owner: np.ndarray

    def near(self, points: np.ndarray, reach: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The capsules within ``reach`` of each point, measured from their surface.

        Parameters
        ----------
        points : ndarray, shape (N, 2)
        reach : ndarray, shape (N,)
            Per point, mm.

        Returns
        -------
        pairs : ndarray of int, shape (P, 2)
            ``(point index, capsule row)`` with axis distance ``< reach + radius``, in
            the grid search's order.
        distance : ndarray, shape (P,)
            Their axis distances (mm).
        """
        if not len(self.radius) or not len(points):
            return np.zeros((0, 2), dtype=np.intp), np.zeros(0)
        o0, o1 = self.seg[:, 0], self.seg[:, 1]
        grow = float((self.radius + nm.norm(o1 - o0) / 2).max())
        pairs = cross_pairs(points, (o0 + o1) / 2, float(reach.max()) + grow)
        d = point_segment(points[pairs[:, 0]], o0[pairs[:, 1]], o1[pairs[:, 1]])[0]
        keep = d < reach[pairs[:, 0]] + self.radius[pairs[:, 1]]
        return pairs[keep], d[keep]

    @classmethod
    def of(cls, obstacles: tuple[Obstacle, ...]) -> CapsuleTable:
        """The table of ``obstacles``' capsules, in order."""
        rows = [(k, row) for k, o in enumerate(obstacles) for row in o.capsules]
        data = np.array([r for _, r in rows], dtype=float).reshape(-1, 5)
        return cls(
            seg=data[:, :4].reshape(-1, 2, 2).copy(),
            radius=data[:, 4].copy(),
            owner=np.array([k for k, _ in rows], dtype=np.intp),
        )
