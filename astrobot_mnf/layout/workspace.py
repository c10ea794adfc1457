"""Workspace geometry with shapely: patrol zones, coverage, overlaps.

A robot's *patrol zone* is the set of fiber positions its joint limits allow.
With a full alpha range it is the annulus between the inner and outer fiber
radius; with a partial alpha range it is the union of the cells of a fine
joint-space grid mapped into the focal plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import cKDTree

from astrobot_mnf import kinematics as kin
from astrobot_mnf import progress
from astrobot_mnf.layout.model import Layout

_QUAD_SEGS = 32  # segments per quarter circle: area error below 0.1 %


def patrol_zones(layout: Layout) -> np.ndarray:
    """Patrol-zone polygons, one shapely geometry per robot (offline robots: empty).

    Returns
    -------
    ndarray of shapely.Geometry, shape (N,)
    """
    arr = layout.arrays
    rmin, rmax = kin.patrol_radii(arr)
    centres = shapely.points(arr.base)
    outer = shapely.buffer(centres, rmax, quad_segs=_QUAD_SEGS)
    inner = shapely.buffer(centres, np.maximum(rmin, 0.0), quad_segs=_QUAD_SEGS)
    full_alpha = (arr.alpha_limits[:, 1] - arr.alpha_limits[:, 0]) >= 2 * math.pi - 1e-9
    zones = np.where(rmin > 1e-9, shapely.difference(outer, inner), outer)
    for i in np.flatnonzero(~full_alpha):
        zones[i] = _partial_zone(arr, i)
    zones[arr.offline] = shapely.Polygon()
    return zones


def _partial_zone(arr, i: int, n_alpha: int = 90, n_beta: int = 30):
    """Patrol zone of one robot with a partial alpha range, from a joint-space grid."""
    a = np.linspace(*arr.alpha_limits[i], n_alpha + 1)
    b = np.linspace(*arr.beta_limits[i], n_beta + 1)
    aa, bb = np.meshgrid(a, b, indexing="ij")
    _, ub, el = kin.arm_frame(
        arr.orientation[i], arr.base[i], arr.alpha_len[i], np.stack([aa, bb], axis=-1)
    )
    fib = el + arr.beta_len[i] * ub
    x, y = fib[..., 0], fib[..., 1]
    corners = [
        (x[:-1, :-1], y[:-1, :-1]),
        (x[1:, :-1], y[1:, :-1]),
        (x[1:, 1:], y[1:, 1:]),
        (x[:-1, 1:], y[:-1, 1:]),
    ]
    ring = np.stack([np.stack([cx.ravel(), cy.ravel()], -1) for cx, cy in corners], axis=1)
    cells = shapely.polygons(ring)
    return shapely.make_valid(shapely.union_all(shapely.buffer(cells, 1e-6)))


def field_region(layout: Layout):
    """The region coverage is measured over.

    The field-boundary disc when the layout has a ``field_radius``; otherwise the
    convex hull of all robot bases and obstacle axes (the populated plate). When that
    hull has no area (one robot, or all of them on a line) it is grown by the largest
    robot reach, so the region is the disc or stadium the robots can reach.
    """
    if layout.field_radius is not None:
        return shapely.buffer(shapely.Point(0.0, 0.0), layout.field_radius, quad_segs=64)
    pts = layout.arrays.base
    fxy = layout.obstacle_capsules.seg.reshape(-1, 2)
    if len(fxy):
        pts = np.vstack([pts, fxy])
    hull = shapely.convex_hull(shapely.multipoints(pts))
    if hull.area > 0:
        return hull
    _, rmax = kin.patrol_radii(layout.arrays)
    return shapely.buffer(hull, float(rmax.max()), quad_segs=_QUAD_SEGS)


@dataclass(frozen=True)
class Coverage:
    """Coverage of the field by patrol zones.

    Attributes
    ----------
    field_area : float
        Area of :func:`field_region` (mm^2).
    fractions : dict
        ``{1: f1, 2: f2, 3: f3}``: fraction of the field reachable by at least
        1, 2, 3 robots (0 when every robot is offline; None when no sample point
        lies in the field).
    mean_multiplicity : float or None
        Mean number of robots that can reach a point of the field.
    patrol_area_mean : float or None
        Mean patrol-zone area (mm^2) of the online robots (None: all offline).
    overlap_neighbours_mean : float or None
        Mean number of other robots whose patrol zone overlaps a robot's.
    overlap_fraction_mean : float or None
        Mean fraction of a robot's patrol zone that some other robot also reaches.
    """

    field_area: float
    fractions: dict
    mean_multiplicity: float | None
    patrol_area_mean: float | None
    overlap_neighbours_mean: float | None
    overlap_fraction_mean: float | None

    def to_dict(self) -> dict:
        """A JSON-ready dictionary."""
        return {
            "field_area_mm2": self.field_area,
            "coverage": {f">={k}": v for k, v in self.fractions.items()},
            "mean_multiplicity": self.mean_multiplicity,
            "patrol_area_mean_mm2": self.patrol_area_mean,
            "overlap_neighbours_mean": self.overlap_neighbours_mean,
            "overlap_fraction_mean": self.overlap_fraction_mean,
        }


#: The most grid points of the multi-coverage estimate (some 8,000 robots at the
#: default resolution; bigger layouts get a coarser grid, memory stays ~0.5 GB).
MAX_SAMPLES = 4_000_000
#: Robots whose sample points are gathered at once (bounds the candidate lists' memory).
_CHUNK = 512


def _multiplicity(zones, arr, rmax, px, py) -> np.ndarray:
    """How many online robots' patrol zones contain each sample point.

    The candidate points of each robot (those within its reach) come from a k-d tree,
    a chunk of robots at a time so that the lists never hold more than
    :data:`_CHUNK` robots' points; a stage line reports the progress on big layouts.
    """
    counts = np.zeros(px.size, dtype=np.int32)
    tree = cKDTree(np.stack([px, py], -1))
    n = len(arr.base)
    for start in range(0, n, _CHUNK):
        if n > 4 * _CHUNK:
            progress.stage("coverage: robots %d-%d of %d", start + 1, min(start + _CHUNK, n), n)
        stop = min(start + _CHUNK, n)
        found = tree.query_ball_point(arr.base[start:stop], rmax[start:stop] + 1e-9)
        for i, cand in enumerate(found, start):
            if cand and not arr.offline[i]:
                cand = np.asarray(cand)
                counts[cand] += shapely.contains_xy(zones[i], px[cand], py[cand])
    return counts


def _overlaps(zones, pairs: np.ndarray, areas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per robot: how many neighbours' zones overlap its own, and what fraction of it.

    ``pairs`` (P, 2) are the candidate pairs. Each robot's pairs are found by one
    sort (not a scan of every pair per robot), and the intersections are made a
    chunk of :data:`_CHUNK` robots at a time, so memory stays bounded on any layout
    (each intersection is computed once for each of its two robots).
    """
    n = len(areas)
    neighbours, shared = np.zeros(n, dtype=np.int64), np.zeros(n)
    if not len(pairs):
        return neighbours, shared
    robot = np.concatenate([pairs[:, 0], pairs[:, 1]])
    other = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.argsort(robot, kind="stable")
    robot, other = robot[order], other[order]
    bounds = np.searchsorted(robot, np.arange(0, n + _CHUNK, _CHUNK))
    for c, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        if hi == lo:
            continue
        if n > 4 * _CHUNK:
            first, last = c * _CHUNK + 1, min(n, (c + 1) * _CHUNK)
            progress.stage("overlaps: robots %d-%d of %d", first, last, n)
        inter = shapely.intersection(zones[robot[lo:hi]], zones[other[lo:hi]])
        keep = shapely.area(inter) > 1e-9
        rows, pieces = robot[lo:hi][keep], inter[keep]
        neighbours += np.bincount(rows, minlength=n)
        starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]]) if len(rows) else []
        for a, b in zip(starts, np.r_[starts[1:], len(rows)], strict=True):
            i = rows[a]  # one union per robot; not a per-step path
            shared[i] = shapely.area(shapely.union_all(pieces[a:b])) / max(areas[i], 1e-12)
    return neighbours, shared


def coverage(layout: Layout, samples_per_pitch: int = 24) -> Coverage:
    """Coverage fractions and overlap statistics of a layout.

    Multi-coverage is measured on a regular grid of points inside the field
    (``samples_per_pitch`` points per pitch length along each axis; the default
    gives about 500 points per robot, and at most :data:`MAX_SAMPLES` points in all).
    Time grows linearly with the robots (some 10 ms per robot here), memory is
    bounded; stage lines report the progress on big layouts. Each point is tested against the patrol
    zones of nearby robots with ``shapely.contains_xy``, so the counts are exact
    for the points; the fractions carry a sampling error well below 1 %.
    Overlap statistics are exact shapely polygon intersections.

    Parameters
    ----------
    layout : Layout
    samples_per_pitch : int
        Grid resolution.

    Returns
    -------
    Coverage
    """
    zones = patrol_zones(layout)
    region = field_region(layout)
    arr = layout.arrays
    _, rmax = kin.patrol_radii(arr)
    step = layout.estimated_pitch() / samples_per_pitch
    if not math.isfinite(step):
        step = float(rmax.max()) / samples_per_pitch
    x0, y0, x1, y1 = region.bounds
    # at most MAX_SAMPLES points (memory): on huge layouts the grid is coarser
    step = max(step, math.sqrt((x1 - x0) * (y1 - y0) / MAX_SAMPLES))
    xs = np.arange(x0 + step / 2, x1, step)
    ys = np.arange(y0 + step / 2, y1, step)
    gx, gy = (g.ravel() for g in np.meshgrid(xs, ys))
    inside = shapely.contains_xy(region, gx, gy)
    px, py = gx[inside], gy[inside]
    counts = _multiplicity(zones, arr, rmax, px, py)
    # no sample point in the field (a sliver of a field): the fractions are undefined
    fractions = {
        k: float(np.count_nonzero(counts >= k)) / px.size if px.size else None for k in (1, 2, 3)
    }

    areas = shapely.area(zones)
    online = np.flatnonzero(~arr.offline)
    pairs = cKDTree(arr.base[online]).query_pairs(2 * float(rmax.max()), output_type="ndarray")
    pairs = online[pairs] if len(pairs) else np.zeros((0, 2), int)
    nb, shared = _overlaps(zones, pairs, areas)

    def mean(values):  # over the online robots; None when every robot is offline
        return float(values[online].mean()) if online.size else None

    return Coverage(
        field_area=float(region.area),
        fractions=fractions,
        mean_multiplicity=float(counts.mean()) if counts.size else None,
        patrol_area_mean=mean(areas),
        overlap_neighbours_mean=mean(nb),
        overlap_fraction_mean=mean(shared),
    )
