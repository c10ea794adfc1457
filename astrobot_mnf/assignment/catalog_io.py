"""Catalog files: CSV and JSON readers and the writer (:class:`~.catalog.Catalog`).

CSV files have a header line with the columns ``id`` and either ``x, y`` (mm) or
``ra, dec`` (deg), then any of ``weight, fiber, type, priority, visits``
(``docs/assignment.md``); ``#`` lines are comments. JSON files are
``{"format": "astrobot-mnf-catalog", "version": 1, "targets": [{...}, ...]}`` or a
bare list of such objects. Every error names the file, the line (or JSON path)
and the field.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from astrobot_mnf import csvfile
from astrobot_mnf.assignment.catalog import Catalog, CatalogError
from astrobot_mnf.atomic import write_text_atomic
from astrobot_mnf.validation import parse_json as strict_json
from astrobot_mnf.validation import read_text, target_list_document

FORMAT = "astrobot-mnf-catalog"
VERSION = 1
POSITIONS = (("x", "y"), ("ra", "dec"))
OPTIONAL = ("weight", "fiber", "type", "priority", "visits")
COLUMNS = ("id", "x", "y", "ra", "dec", *OPTIONAL)
_TOP_KEYS = {"format", "version", "units", "name", "targets"}
_DEFAULTS = {"weight": "1", "fiber": "", "type": "science", "priority": "0", "visits": "1"}


def _position_columns(present, where: str, source: str) -> tuple[str, str]:
    """``("x", "y")`` or ``("ra", "dec")``: exactly one pair, complete."""
    pairs = [p for p in POSITIONS if p[0] in present or p[1] in present]
    if len(pairs) != 1:
        what = "both x, y and ra, dec" if pairs else "no position (x, y or ra, dec)"
        raise CatalogError(f"{where}: {what}", source or None)
    for c in pairs[0]:
        if c not in present:
            what = "column " if where == "header" else ""
            raise CatalogError(f"{where}: missing {what}{c!r}", source or None)
    return pairs[0]


# -- CSV ----------------------------------------------------------------------
def parse_catalog_csv(text: str, source: str = "catalog") -> Catalog:
    """Parse a catalog CSV (header ``id,x,y`` or ``id,ra,dec``, then optional columns)."""
    table = csvfile.parse(text, source, CatalogError)
    if not table.header:
        raise CatalogError("empty CSV (expected a header line)", source)
    header = table.header
    unknown = [h for h in header if h not in COLUMNS]
    if unknown or "id" not in header or len(set(header)) != len(header):
        what = (
            f"unknown column {unknown[0]!r}"
            if unknown
            else "missing column 'id'"
            if "id" not in header
            else "repeated column"
        )
        raise CatalogError(f"header: {what} (columns: {', '.join(COLUMNS)})", source)
    pos = _position_columns(header, "header", source)
    width = len(header)
    for number, cells in table.rows:
        if len(cells) != width:
            raise CatalogError(
                f"line {number}: {len(cells)} cells, header has {width} columns", source
            )
    cols = {h: [cells[c].strip() for _, cells in table.rows] for c, h in enumerate(header)}
    rows = tuple(f"line {r.line}" for r in table.rows)
    for c in OPTIONAL:
        if c in cols:
            cols[c] = [v or _DEFAULTS[c] for v in cols[c]]
    xy = np.stack([_numbers(cols[c], c, rows, source) for c in pos], axis=1).reshape(-1, 2)
    num = {
        c: _numbers(cols[c], c, rows, source) for c in ("weight", "priority", "visits") if c in cols
    }
    return Catalog.from_arrays(
        cols["id"],
        np.full_like(xy, np.nan) if pos[0] == "ra" else xy,
        num.get("weight"),
        cols.get("fiber"),
        type=cols.get("type"),
        priority=num.get("priority"),
        visits=num.get("visits"),
        radec=xy if pos[0] == "ra" else None,
        source=source,
        rows=rows,
    )


def _numbers(cells: list[str], field: str, rows: tuple, source: str) -> np.ndarray:
    try:
        return np.array(cells, dtype=float)
    except ValueError:
        for k, cell in enumerate(cells):  # only on error: find the row to name
            try:
                float(cell)
            except ValueError:
                raise CatalogError(f"{rows[k]}, {field}: not a number: {cell!r}", source) from None
        raise  # pragma: no cover - numpy and float() disagree


# -- JSON ---------------------------------------------------------------------
def parse_catalog_json(text: str, source: str = "catalog") -> Catalog:
    """Parse a catalog JSON document (an object with ``targets`` or a bare list)."""
    doc = strict_json(text, source, CatalogError)
    try:
        doc, raw = target_list_document(
            doc, FORMAT, VERSION, _TOP_KEYS, {"length": "mm"}, CatalogError
        )
        name = doc.get("name", "")
        if not isinstance(name, str):
            raise CatalogError(f"$.name: expected a string, got {name!r}")
        rows = tuple(f"$.targets[{k}]" for k in range(len(raw)))
        entries = [_entry(e, rows[k]) for k, e in enumerate(raw)]
    except CatalogError as exc:
        raise CatalogError(exc.detail, source) from None
    sky = bool(entries) and entries[0]["sky"]
    if any(e["sky"] != sky for e in entries):
        k = next(k for k, e in enumerate(entries) if e["sky"] != sky)
        raise CatalogError(f"{rows[k]}: mixes x, y and ra, dec rows", source)
    col = {key: [e[key] for e in entries] for key in ("id", "p", "weight", "fiber", "type")}
    col.update({key: [e[key] for e in entries] for key in ("priority", "visits")})
    pos = np.asarray(col["p"], float).reshape(-1, 2)
    return Catalog.from_arrays(
        col["id"],
        np.full_like(pos, np.nan) if sky else pos,
        col["weight"],
        col["fiber"],
        name,
        type=col["type"],
        priority=np.asarray(col["priority"], dtype=object),
        visits=np.asarray(col["visits"], dtype=object),
        radec=pos if sky else None,
        source=source,
        rows=rows,
    )


def _entry(raw, path: str) -> dict:
    if not isinstance(raw, dict):
        raise CatalogError(f"{path}: expected an object, got {type(raw).__name__}")
    extra = sorted(set(raw) - set(COLUMNS))
    if extra:
        raise CatalogError(f"{path}.{extra[0]}: unknown key (allowed: {', '.join(COLUMNS)})")
    if "id" not in raw:
        raise CatalogError(f"{path}: missing 'id'")
    pos = _position_columns(raw, path, "")
    tid = raw["id"]
    if isinstance(tid, bool) or not isinstance(tid, int | str):
        raise CatalogError(f"{path}.id: expected a string or an integer, got {tid!r}")
    out = {"id": str(tid), "sky": pos[0] == "ra", "p": [], "weight": 1.0}
    for key in (*pos, "weight"):
        v = raw.get(key, 1.0)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise CatalogError(f"{path}.{key}: expected a finite number, got {v!r}")
        if key == "weight":
            out["weight"] = float(v)
        else:
            out["p"].append(float(v))
    for key in ("fiber", "type"):
        v = raw.get(key, _DEFAULTS[key])
        if not isinstance(v, str):
            raise CatalogError(f"{path}.{key}: expected a string, got {v!r}")
        out[key] = v
    for key in ("priority", "visits"):
        v = raw.get(key, int(_DEFAULTS[key]))
        if isinstance(v, bool) or not isinstance(v, int):
            raise CatalogError(f"{path}.{key}: expected an integer, got {v!r}")
        out[key] = v
    return out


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


def _columns(catalog: Catalog) -> list[str]:
    """The columns worth writing: position, weight, fiber, and the survey columns in use."""
    cols = ["id", *(("ra", "dec") if catalog.radec is not None else ("x", "y")), "weight", "fiber"]
    used = {
        "type": (catalog.type != "science").any(),
        "priority": (catalog.priority != 0).any(),
        "visits": (catalog.visits != 1).any(),
    }
    return cols + [c for c, u in used.items() if u]


def _row(catalog: Catalog, k: int, cols: list[str]) -> dict:
    pos = catalog.radec if catalog.radec is not None else catalog.xy
    value = {
        "id": str(catalog.ids[k]),
        "x": float(pos[k, 0]), "y": float(pos[k, 1]), "ra": float(pos[k, 0]),
        "dec": float(pos[k, 1]), "weight": float(catalog.weight[k]),
        "fiber": str(catalog.fiber[k]), "type": str(catalog.type[k]),
        "priority": int(catalog.priority[k]), "visits": int(catalog.visits[k]),
    }  # fmt: skip
    return {c: value[c] for c in cols}


def save_catalog(catalog: Catalog, path: str | Path) -> None:
    """Write a catalog as CSV (``.csv``) or JSON (anything else), atomically."""
    path = Path(path)
    cols = _columns(catalog)
    rows = [_row(catalog, k, cols) for k in range(len(catalog))]
    if path.suffix.lower() == ".csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            w.writerow([repr(v) if isinstance(v, float) else v for v in r.values()])
        text = buf.getvalue()
    else:
        for r in rows:
            if not r["fiber"]:
                del r["fiber"]
        doc = {"format": FORMAT, "version": VERSION, "name": catalog.name, "targets": rows}
        text = json.dumps(doc, indent=1) + "\n"
    try:
        write_text_atomic(path, text)
    except OSError as exc:
        raise CatalogError(f"cannot write: {exc.strerror}", str(path)) from None
