"""Target catalogs: the targets of one field, before any robot is chosen.

A catalog row is a target id, its position — focal-plane ``x, y`` (mm, layout
frame) or sky ``ra, dec`` (deg, projected by :mod:`astrobot_mnf.assignment.sky`)
— and optional columns:

- ``weight`` (> 0, larger is more valuable, default 1);
- ``fiber``: the fiber that must observe it (default: any science fiber);
- ``type``: ``science`` (default), ``sky`` or ``standard`` (calibration targets,
  counted by ``--min-sky`` / ``--min-standards``);
- ``priority``: an integer class (default 0); higher classes come first: the
  weight of the highest class is maximised, then the next, lexicographically;
- ``visits``: exposures the target needs (integer >= 1, default 1); it counts as
  completed only when all are observed.

The files are read by :mod:`astrobot_mnf.assignment.catalog_io`. Every problem
raises :class:`CatalogError` naming the file, the line (or JSON path) and the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf import seeds
from astrobot_mnf.errors import InputError

#: Target types; the two calibration types are counted by the calibration minimums.
TYPES = ("science", "sky", "standard")
CALIBRATION = ("sky", "standard")


class CatalogError(InputError):
    """A target catalog is invalid."""


@dataclass(frozen=True)
class Catalog:
    """Targets of one field.

    Attributes
    ----------
    ids : ndarray of str, shape (K,)
        Unique target ids.
    xy : ndarray, shape (K, 2)
        Focal-plane positions (mm); ``nan`` until an RA/Dec catalog is projected.
    weight : ndarray, shape (K,)
        Value of observing each target (> 0).
    fiber : ndarray of str, shape (K,)
        Required fiber name, ``""`` for any science fiber.
    name : str
        Free text (informative only).
    type : ndarray of str, shape (K,)
        ``science``, ``sky`` or ``standard`` (:data:`TYPES`).
    priority : ndarray of int, shape (K,)
        Priority class (higher first).
    visits : ndarray of int, shape (K,)
        Exposures each target needs (>= 1).
    radec : ndarray, shape (K, 2) or None
        Sky positions (deg) of an RA/Dec catalog.
    source : str
        The file it was read from (names it in later errors).
    rows : tuple of str
        Where each row is in the file (``line 17``, ``$.targets[3]``).
    """

    ids: np.ndarray
    xy: np.ndarray
    weight: np.ndarray
    fiber: np.ndarray
    name: str = ""
    type: np.ndarray = field(default=None)  # type: ignore[assignment]
    priority: np.ndarray = field(default=None)  # type: ignore[assignment]
    visits: np.ndarray = field(default=None)  # type: ignore[assignment]
    radec: np.ndarray | None = None
    source: str = ""
    rows: tuple = ()

    def __post_init__(self):
        k = len(self.ids)
        if self.type is None:
            object.__setattr__(self, "type", np.full(k, "science", dtype=object))
        for name in ("priority", "visits"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(k, 0 if name == "priority" else 1))

    def __len__(self) -> int:
        return len(self.ids)

    def row_name(self, k: int) -> str:
        """Where row ``k`` is in its file (``line 17``), or ``row k``."""
        return self.rows[k] if k < len(self.rows) else f"row {k}"

    def error(self, k: int, what: str) -> CatalogError:
        """A :class:`CatalogError` for row ``k``, naming the file and the line."""
        return CatalogError(f"{self.row_name(k)}, {what}", self.source or None)

    @property
    def calibration(self) -> np.ndarray:
        """Boolean ``(K,)``: sky or standard targets."""
        return np.isin(self.type.astype(str), CALIBRATION)

    @property
    def survey(self) -> bool:
        """Whether a row uses a survey column (a non-science type, a priority, visits)."""
        return bool((self.type != "science").any() or (self.priority != 0).any()) or bool(
            (self.visits != 1).any()
        )

    @classmethod
    def from_arrays(
        cls,
        ids,
        xy,
        weight=None,
        fiber=None,
        name: str = "",
        row_name=None,
        *,
        type=None,
        priority=None,
        visits=None,
        radec=None,
        source: str = "",
        rows: tuple = (),
    ) -> Catalog:
        """Build and validate a catalog from arrays (ids are turned into strings).

        ``row_name(k)`` (or ``rows[k]``) names row ``k`` in errors.

        Raises
        ------
        CatalogError
            Wrong shapes, duplicate ids, non-finite positions, weights <= 0,
            unknown types, non-integer priorities, visits < 1.
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        k = len(xy)
        ids = np.asarray([str(v) for v in np.asarray(ids).reshape(-1)], dtype=object)
        weight = np.ones(k) if weight is None else np.asarray(weight, dtype=float).reshape(-1)

        def strings(values, default):
            if values is None:
                return np.full(k, default, dtype=object)
            return np.asarray([str(f) for f in np.asarray(values).reshape(-1)], dtype=object)

        fiber, kind = strings(fiber, ""), strings(type, "science")
        pri = np.zeros(k, np.int64) if priority is None else np.asarray(priority).reshape(-1)
        vis = np.ones(k, np.int64) if visits is None else np.asarray(visits).reshape(-1)
        for fname, arr in (("id", ids), ("weight", weight), ("fiber", fiber), ("type", kind)):
            if len(arr) != k:
                raise CatalogError(f"{fname}: {len(arr)} values for {k} targets")
        if row_name is not None and not rows:
            rows = tuple(row_name(i) for i in range(k))
        pri, vis = _integers(pri, "priority", rows, source), _integers(vis, "visits", rows, source)
        radec = None if radec is None else np.asarray(radec, float)
        cat = cls(ids, xy, weight, fiber, name, kind, pri, vis, radec, source, tuple(rows))
        cat.validate()
        return cat

    def validate(self) -> None:
        """Raise :class:`CatalogError` for the first bad row (vectorised checks)."""
        sky = self.radec is not None
        pos = self.radec if sky else self.xy
        unit = "deg" if sky else "mm"
        checks = (
            ("ra" if sky else "x", ~np.isfinite(pos[:, 0]), f"must be a finite number ({unit})"),
            ("dec" if sky else "y", ~np.isfinite(pos[:, 1]), f"must be a finite number ({unit})"),
            ("weight", ~(np.isfinite(self.weight) & (self.weight > 0)), "must be finite, > 0"),
            ("id", np.array([not s.strip() for s in self.ids], bool), "empty target id"),
            ("type", ~np.isin(self.type.astype(str), TYPES), f"expected one of {', '.join(TYPES)}"),
            ("visits", self.visits < 1, "must be an integer >= 1"),
        )
        if sky:
            checks += (("dec", np.abs(pos[:, 1]) > 90, "must lie in [-90, 90] deg"),)
        for fname, bad, what in checks:
            if bad.any():
                k = int(np.argmax(bad))
                raise self.error(k, f"{fname}: {what}, got {self._value(fname, k)!r}")
        try:  # exact, and raises where the float sum would silently become inf
            math.fsum(self.weight)
        except OverflowError:
            raise CatalogError(
                f"weight: the weights sum to more than a float holds (largest "
                f"{float(self.weight.max())!r}); scale them down, or give orders of "
                "importance as priority classes",
                self.source,
            ) from None
        _, first, counts = np.unique(self.ids.astype(str), return_index=True, return_counts=True)
        if (counts > 1).any():
            dup = first[counts > 1].min()
            second = int(np.flatnonzero(self.ids == self.ids[dup])[1])
            raise self.error(
                second,
                f"id: duplicate target id {self.ids[dup]!r} (first at {self.row_name(int(dup))})",
            )

    def _value(self, fname: str, k: int):
        cols = {"x": (self.xy, 0), "y": (self.xy, 1), "ra": (self.radec, 0), "dec": (self.radec, 1)}
        if fname in cols:
            arr, c = cols[fname]
            return float(arr[k, c])
        value = {"weight": self.weight, "id": self.ids, "type": self.type, "visits": self.visits}
        v = value[fname][k]
        return float(v) if fname == "weight" else int(v) if fname == "visits" else str(v)

    def subset(self, rows) -> Catalog:
        """The catalog restricted to ``rows`` (index array or boolean mask)."""
        idx = np.arange(len(self))[rows]
        labels = tuple(self.row_name(int(i)) for i in idx) if self.rows else ()
        return replace(
            self,
            ids=self.ids[idx], xy=self.xy[idx], weight=self.weight[idx], fiber=self.fiber[idx],
            type=self.type[idx], priority=self.priority[idx], visits=self.visits[idx],
            radec=None if self.radec is None else self.radec[idx], rows=labels,
        )  # fmt: skip

    def with_xy(self, xy: np.ndarray) -> Catalog:
        """The same catalog at focal-plane positions ``xy`` (mm), e.g. once projected."""
        return replace(self, xy=np.asarray(xy, dtype=float).reshape(-1, 2))


def _integers(values: np.ndarray, fname: str, rows: tuple, source: str) -> np.ndarray:
    """``values`` as int64, or a :class:`CatalogError` naming the first non-integer."""
    arr = np.asarray(values)
    if arr.dtype.kind in "iu":
        return arr.astype(np.int64)
    for k, v in enumerate(arr.tolist()):
        ok = isinstance(v, int | float) and not isinstance(v, bool) and float(v).is_integer()
        if not ok or abs(float(v)) > 2**53:
            where = rows[k] if k < len(rows) else f"row {k}"
            raise CatalogError(f"{where}, {fname}: expected an integer, got {v!r}", source or None)
    return arr.astype(np.int64)


def random_catalog(
    layout, n: int, seed: int, weights: tuple[int, int] = (1, 3), radius: float | None = None
) -> Catalog:
    """``n`` targets uniform over the disc that holds every robot's patrol area.

    Parameters
    ----------
    layout : Layout
        The focal plane (its field radius, else the farthest patrol edge, sets the disc).
    n : int
        Number of targets (>= 0).
    seed : int
        Seed of the generator.
    weights : (int, int)
        Integer weights drawn uniformly from ``weights[0]..weights[1]`` inclusive.
    radius : float, optional
        Disc radius (mm) instead of the layout's.
    """
    from astrobot_mnf import kinematics as kin

    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise InputError(f"n: must be an integer >= 0, got {n!r}")
    rng = seeds.generator(seed)
    arr = layout.arrays
    if radius is None:
        _, rmax = kin.patrol_radii(arr)
        radius = float(np.max(nm.hypot(arr.base[:, 0], arr.base[:, 1]) + rmax))
        if layout.field_radius is not None:
            radius = min(radius, float(layout.field_radius))
    r = radius * np.sqrt(rng.uniform(size=n))
    t = rng.uniform(0, 2 * np.pi, n)
    st, ct = nm.sincos(t)
    xy = np.stack([r * ct, r * st], axis=1)
    w = rng.integers(weights[0], weights[1] + 1, n).astype(float)
    return Catalog.from_arrays([f"t{k}" for k in range(n)], xy, w, name=f"random n={n} seed={seed}")
