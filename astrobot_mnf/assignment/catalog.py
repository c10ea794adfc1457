"""Target catalogs: the targets of one pointing, before any robot is chosen.

A catalog row is a target id, its focal-plane position ``x, y`` (mm, layout
frame), an optional ``weight`` (> 0, larger is more valuable, default 1) and an
optional ``fiber`` name (default: any fiber). CSV files have a header line with
the columns ``id, x, y[, weight][, fiber]``; JSON files are
``{"format": "astrobot-mnf-catalog", "version": 1, "targets": [{...}, ...]}`` or
a bare list of such objects. Every problem raises :class:`CatalogError` naming
the file, the row and the field.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from astrobot_mnf import csvfile, seeds
from astrobot_mnf import numerics as nm
from astrobot_mnf.atomic import write_text_atomic
from astrobot_mnf.errors import InputError
from astrobot_mnf.validation import parse_json as strict_json
from astrobot_mnf.validation import read_text, target_list_document

FORMAT = "astrobot-mnf-catalog"
VERSION = 1
COLUMNS = ("id", "x", "y", "weight", "fiber")
_REQUIRED = ("id", "x", "y")
_TOP_KEYS = {"format", "version", "units", "name", "targets"}


class CatalogError(InputError):
    """A target catalog is invalid."""


@dataclass(frozen=True)
class Catalog:
    """Targets of one pointing.

    Attributes
    ----------
    ids : ndarray of str, shape (K,)
        Unique target ids.
    xy : ndarray, shape (K, 2)
        Focal-plane positions (mm).
    weight : ndarray, shape (K,)
        Value of observing each target (> 0).
    fiber : ndarray of str, shape (K,)
        Required fiber name, ``""`` for any fiber.
    name : str
        Free text (informative only).
    """

    ids: np.ndarray
    xy: np.ndarray
    weight: np.ndarray
    fiber: np.ndarray
    name: str = ""

    def __len__(self) -> int:
        return len(self.ids)

    @classmethod
    def from_arrays(
        cls, ids, xy, weight=None, fiber=None, name: str = "", row_name=lambda k: f"row {k}"
    ) -> Catalog:
        """Build and validate a catalog from arrays (ids are turned into strings).

        Raises
        ------
        CatalogError
            Wrong shapes, duplicate ids, non-finite positions or weights <= 0.
        """
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        k = len(xy)
        ids = np.asarray([str(v) for v in np.asarray(ids).reshape(-1)], dtype=object)
        weight = np.ones(k) if weight is None else np.asarray(weight, dtype=float).reshape(-1)
        fiber = (
            np.full(k, "", dtype=object)
            if fiber is None
            else np.asarray([str(f) for f in np.asarray(fiber).reshape(-1)], dtype=object)
        )
        for field, arr in (("id", ids), ("weight", weight), ("fiber", fiber)):
            if len(arr) != k:
                raise CatalogError(f"{field}: {len(arr)} values for {k} targets")
        cat = cls(ids=ids, xy=xy, weight=weight, fiber=fiber, name=name)
        cat.validate(row_name)
        return cat

    def validate(self, row_name=lambda k: f"row {k}") -> None:
        """Raise :class:`CatalogError` for the first bad row (vectorised checks)."""
        checks = (
            ("x", ~np.isfinite(self.xy[:, 0]), "must be a finite number (mm)"),
            ("y", ~np.isfinite(self.xy[:, 1]), "must be a finite number (mm)"),
            ("weight", ~(np.isfinite(self.weight) & (self.weight > 0)), "must be finite, > 0"),
            ("id", np.array([not s.strip() for s in self.ids], bool), "empty target id"),
        )
        for field, bad, what in checks:
            if bad.any():
                k = int(np.argmax(bad))
                value = self.ids[k] if field == "id" else self._value(field, k)
                raise CatalogError(f"{row_name(k)}, {field}: {what}, got {value!r}")
        _, first, counts = np.unique(self.ids.astype(str), return_index=True, return_counts=True)
        if (counts > 1).any():
            dup = first[counts > 1].min()
            second = int(np.flatnonzero(self.ids == self.ids[dup])[1])
            raise CatalogError(
                f"{row_name(second)}, id: duplicate target id {self.ids[dup]!r} "
                f"(first at {row_name(int(dup))})"
            )

    def _value(self, field: str, k: int):
        if field == "weight":
            return float(self.weight[k])
        return float(self.xy[k, 0 if field == "x" else 1])

    def subset(self, rows) -> Catalog:
        """The catalog restricted to ``rows`` (index array or boolean mask)."""
        return Catalog(
            self.ids[rows], self.xy[rows], self.weight[rows], self.fiber[rows], self.name
        )


# -- CSV ----------------------------------------------------------------------
def parse_catalog_csv(text: str, source: str = "catalog") -> Catalog:
    """Parse a catalog CSV (header ``id,x,y[,weight][,fiber]``; ``#`` lines are comments)."""
    table = csvfile.parse(text, source, CatalogError)
    if not table.header:
        raise CatalogError("empty CSV (expected a header line)", source)
    header = table.header
    unknown = [h for h in header if h not in COLUMNS]
    missing = [c for c in _REQUIRED if c not in header]
    if unknown or missing or len(set(header)) != len(header):
        what = (
            f"unknown column {unknown[0]!r}"
            if unknown
            else f"missing column {missing[0]!r}"
            if missing
            else "repeated column"
        )
        raise CatalogError(f"header: {what} (columns: {', '.join(COLUMNS)})", source)
    width = len(header)
    for number, cells in table.rows:
        if len(cells) != width:
            raise CatalogError(
                f"line {number}: {len(cells)} cells, header has {width} columns", source
            )
    cols = {h: [cells[c].strip() for _, cells in table.rows] for c, h in enumerate(header)}

    def line(k):
        return f"line {table.rows[k].line}"

    xy = np.stack([_numbers(cols[c], c, line, source) for c in ("x", "y")], axis=1)
    weight = (
        _numbers([v or "1" for v in cols["weight"]], "weight", line, source)
        if "weight" in cols
        else None
    )
    try:
        cat = Catalog.from_arrays(
            cols["id"], xy.reshape(-1, 2), weight, cols.get("fiber"), row_name=line
        )
    except CatalogError as exc:
        raise CatalogError(exc.detail, source) from None
    return cat


def _numbers(cells: list[str], field: str, line, source: str) -> np.ndarray:
    try:
        return np.array(cells, dtype=float)
    except ValueError:
        for k, cell in enumerate(cells):  # only on error: find the row to name
            try:
                float(cell)
            except ValueError:
                raise CatalogError(f"{line(k)}, {field}: not a number: {cell!r}", source) from None
        raise  # pragma: no cover - numpy and float() disagree


# -- JSON ---------------------------------------------------------------------
def parse_catalog_json(text: str, source: str = "catalog") -> Catalog:
    """Parse a catalog JSON document (an object with ``targets`` or a bare list)."""
    doc = strict_json(text, source, CatalogError)
    try:
        doc, raw = target_list_document(
            doc, FORMAT, VERSION, _TOP_KEYS, {"length": "mm"}, CatalogError
        )
        entries = [_entry(e, f"$.targets[{k}]") for k, e in enumerate(raw)]
        name = doc.get("name", "")
        if not isinstance(name, str):
            raise CatalogError(f"$.name: expected a string, got {name!r}")
        ids, x, y, w, f = (list(c) for c in zip(*entries, strict=True)) if entries else [[]] * 5
        xy = np.stack([x, y], axis=-1) if entries else []
        cat = Catalog.from_arrays(ids, xy, w, f, name, row_name=lambda k: f"$.targets[{k}]")
    except CatalogError as exc:
        raise CatalogError(exc.detail, source) from None
    return cat


def _entry(raw, path: str) -> tuple:
    if not isinstance(raw, dict):
        raise CatalogError(f"{path}: expected an object, got {type(raw).__name__}")
    extra = sorted(set(raw) - set(COLUMNS))
    if extra:
        raise CatalogError(f"{path}.{extra[0]}: unknown key (allowed: {', '.join(COLUMNS)})")
    for key in _REQUIRED:
        if key not in raw:
            raise CatalogError(f"{path}: missing {key!r}")
    tid = raw["id"]
    if isinstance(tid, bool) or not isinstance(tid, int | str):
        raise CatalogError(f"{path}.id: expected a string or an integer, got {tid!r}")
    vals = []
    for key in ("x", "y", "weight"):
        v = raw.get(key, 1.0)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise CatalogError(f"{path}.{key}: expected a finite number, got {v!r}")
        vals.append(float(v))
    fiber = raw.get("fiber", "")
    if not isinstance(fiber, str):
        raise CatalogError(f"{path}.fiber: expected a fiber name, got {fiber!r}")
    return str(tid), vals[0], vals[1], vals[2], fiber


# -- files --------------------------------------------------------------------
def load_catalog(path: str | Path) -> Catalog:
    """Read a catalog file: ``.csv`` as CSV, everything else as JSON.

    Raises
    ------
    CatalogError
        Missing, empty or malformed file, naming the file, the row and the field.
    """
    path = Path(path)
    text = read_text(path, CatalogError)
    if path.suffix.lower() == ".csv":
        return parse_catalog_csv(text, str(path))
    return parse_catalog_json(text, str(path))


def save_catalog(catalog: Catalog, path: str | Path) -> None:
    """Write a catalog as CSV (``.csv``) or JSON (anything else), atomically."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(COLUMNS)
        for tid, (x, y), wt, f in zip(
            catalog.ids, catalog.xy, catalog.weight, catalog.fiber, strict=True
        ):
            w.writerow([tid, repr(float(x)), repr(float(y)), repr(float(wt)), f])
        text = buf.getvalue()
    else:
        rows = []
        for tid, (x, y), wt, f in zip(
            catalog.ids, catalog.xy, catalog.weight, catalog.fiber, strict=True
        ):
            row = {"id": str(tid), "x": float(x), "y": float(y), "weight": float(wt)}
            if f:
                row["fiber"] = str(f)
            rows.append(row)
        doc = {"format": FORMAT, "version": VERSION, "name": catalog.name, "targets": rows}
        text = json.dumps(doc, indent=1) + "\n"
    try:
        write_text_atomic(path, text)
    except OSError as exc:
        raise CatalogError(f"cannot write: {exc.strerror}", str(path)) from None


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
