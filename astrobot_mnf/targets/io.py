"""Target files: JSON and CSV, read and written.

A target names a robot by id and gives either the fiber position ``x, y`` (mm,
layout frame) or the joint angles ``alpha, beta`` (deg). Reading validates the
file's *form* (types, finiteness, columns); whether each target suits the layout
is decided by :func:`astrobot_mnf.targets.assign.assign_targets`, which reports
per-target problems instead of failing.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from astrobot_mnf import csvfile
from astrobot_mnf.atomic import write_text_atomic
from astrobot_mnf.errors import TargetsError
from astrobot_mnf.validation import parse_json as strict_json
from astrobot_mnf.validation import read_text, target_list_document

FORMAT = "astrobot-mnf-targets"
VERSION = 1
_ENTRY_KEYS = {"robot", "x", "y", "alpha", "beta", "fiber"}
#: Accepted and ignored: ``catalog_id`` is written by ``astrobot-mnf assign`` for the user.
_IGNORED_KEYS = {"catalog_id"}
#: CSV columns that describe the file, not a target: the layout it was made for (the
#: JSON's ``layout`` and ``robots``), the same value on every row that fills them.
_FILE_COLUMNS = ("layout", "layout_robots")
_TOP_KEYS = {"format", "version", "units", "layout", "robots", "seed", "targets"}


@dataclass(frozen=True)
class Targets:
    """Targets as read from a file, before matching them to a layout.

    Attributes
    ----------
    robot_ids : ndarray of int, shape (K,)
    xy : ndarray, shape (K, 2)
        Fiber positions (mm); ``nan`` rows for targets given as angles.
    angles : ndarray, shape (K, 2)
        ``(alpha, beta)`` in **radians**; ``nan`` rows for targets given as x/y.
    layout_name : str
        The name of the layout the file says it was made for ('' when unknown);
        :func:`~astrobot_mnf.targets.assign.check_layout_match` compares it.
    seed : int or None
        The seed that generated a random field, when known.
    layout_robots : int or None
        The robot count of the layout the file was made for, when known.
    fibers : tuple of str
        Per target, the fiber its x, y is for (``"metrology"``, ``"apogee"``,
        ``"boss"``, ... as the layout's robots name them; ``""`` for the default
        fiber); empty when no target names one. Ignored for alpha/beta targets.
    """

    robot_ids: np.ndarray
    xy: np.ndarray
    angles: np.ndarray
    layout_name: str = ""
    seed: int | None = None
    layout_robots: int | None = None
    fibers: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.robot_ids)

    @property
    def given_as_angles(self) -> np.ndarray:
        """Boolean ``(K,)``: the target was given as alpha/beta."""
        return ~np.isnan(self.angles[:, 0])


#: Largest target coordinate (mm) and joint angle (deg) a file may give: far beyond any
#: focal plane, and small enough that the kinematics never overflow.
MAX_MAGNITUDE = {"x": 1e6, "y": 1e6, "alpha": 1e6, "beta": 1e6}


def _entry(raw, path: str) -> tuple[int, tuple, tuple]:
    if not isinstance(raw, dict):
        raise TargetsError(f"{path}: expected an object, got {type(raw).__name__}")
    extra = sorted(set(raw) - _ENTRY_KEYS - _IGNORED_KEYS)
    if extra:
        raise TargetsError(
            f"{path}.{extra[0]}: unknown key (allowed: robot, x, y, alpha, beta, fiber)"
        )
    rid = raw.get("robot")
    if isinstance(rid, bool) or not isinstance(rid, int):
        raise TargetsError(f"{path}.robot: expected an integer robot id, got {rid!r}")
    if not -(2**63) <= rid < 2**63:
        raise TargetsError(f"{path}.robot: robot id out of range, got {rid!r}")
    has_xy = "x" in raw or "y" in raw
    has_ang = "alpha" in raw or "beta" in raw
    if has_xy == has_ang:
        raise TargetsError(f"{path}: give either x and y, or alpha and beta")
    keys = ("x", "y") if has_xy else ("alpha", "beta")
    vals = []
    for key in keys:
        v = raw.get(key)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise TargetsError(f"{path}.{key}: expected a number, got {v!r}")
        try:
            f = float(v)
        except OverflowError:  # a JSON integer beyond every float
            f = math.inf
        if not math.isfinite(f):
            raise TargetsError(f"{path}.{key}: must be finite, got {v!r:.40}")
        if abs(f) > MAX_MAGNITUDE[key]:
            raise TargetsError(
                f"{path}.{key}: {f:g} is beyond any focal plane (|{key}| <= "
                f"{MAX_MAGNITUDE[key]:g} {'mm' if key in 'xy' else 'deg'})"
            )
        vals.append(f)
    nan2 = (math.nan, math.nan)
    fiber = raw.get("fiber", "")
    if not isinstance(fiber, str) or (fiber and not fiber.strip()) or fiber != fiber.strip():
        raise TargetsError(f"{path}.fiber: expected a fiber name, got {fiber!r}")
    if has_xy:
        return rid, tuple(vals), nan2, fiber
    return rid, nan2, (math.radians(vals[0]), math.radians(vals[1])), fiber


def _build(entries, layout_name="", seed=None, layout_robots=None) -> Targets:
    ids = np.array([e[0] for e in entries], dtype=np.int64)
    xy = np.array([e[1] for e in entries], dtype=float).reshape(-1, 2)
    ang = np.array([e[2] for e in entries], dtype=float).reshape(-1, 2)
    fibers = tuple(e[3] for e in entries) if any(e[3] for e in entries) else ()
    return Targets(
        robot_ids=ids,
        xy=xy,
        angles=ang,
        layout_name=layout_name,
        seed=seed,
        layout_robots=layout_robots,
        fibers=fibers,
    )


def parse_json(text: str, source: str = "targets") -> Targets:
    """Parse a targets JSON document (see ``docs/formats.md``)."""
    doc = strict_json(text, source, TargetsError)
    try:
        doc, raw = target_list_document(
            doc, FORMAT, VERSION, _TOP_KEYS, {"length": "mm", "angle": "deg"}, TargetsError
        )
        entries = [_entry(e, f"$.targets[{k}]") for k, e in enumerate(raw)]
        seed = doc.get("seed")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
            raise TargetsError(f"$.seed: expected an integer, got {seed!r}")
        name = doc.get("layout", "")
        if not isinstance(name, str):
            raise TargetsError(f"$.layout: expected a string, got {name!r}")
        robots = doc.get("robots")
        if robots is not None and (
            isinstance(robots, bool) or not isinstance(robots, int) or robots < 1
        ):
            raise TargetsError(f"$.robots: expected a robot count >= 1, got {robots!r}")
    except TargetsError as exc:
        raise TargetsError(exc.detail, source) from None
    return _build(entries, name, seed, robots)


def parse_csv(text: str, source: str = "targets") -> Targets:
    """Parse a targets CSV: header with ``robot`` and ``x,y`` and/or ``alpha,beta``.

    Each row fills either its x/y cells or its alpha/beta cells (deg). The optional
    ``layout`` and ``layout_robots`` columns (as :func:`save_targets` writes them)
    name the layout the file was made for; every row that fills them gives the same
    value. Lines starting with ``#`` are comments; ``# layout: NAME`` and
    ``# robots: N`` comments (files written before those columns) say the same.
    """
    table = csvfile.parse(text, source, TargetsError)
    found = _comment_meta(table.comments)
    if not table.header:
        raise TargetsError("empty CSV (expected a header line)", source)
    header = table.header
    unknown = sorted(set(header) - _ENTRY_KEYS - _IGNORED_KEYS - set(_FILE_COLUMNS))
    if "robot" not in header or unknown:
        what = f"unknown column {unknown[0]!r}" if unknown else "missing robot"
        columns = "robot, x, y, alpha, beta, fiber, layout, layout_robots"
        raise TargetsError(f"header: {what} (columns: {columns})", source)
    entries = []
    for line, cells in table.rows:
        if len(cells) > len(header):
            raise TargetsError(f"line {line}: more cells than header columns", source)
        raw: dict = {}
        for key, cell in dict(zip(header, cells, strict=False)).items():
            cell = cell.strip()
            if not cell or key in _IGNORED_KEYS:
                continue
            if key in _FILE_COLUMNS:
                found.append((key, cell, f"line {line}, column {key}"))
                continue
            try:
                raw[key] = cell if key == "fiber" else int(cell) if key == "robot" else float(cell)
            except ValueError:
                raise TargetsError(
                    f"line {line}, column {key}: not a number: {cell!r}", source
                ) from None
        try:
            entries.append(_entry(raw, f"line {line}"))
        except TargetsError as exc:
            raise TargetsError(exc.detail, source) from None
    meta = _file_meta(found, source)
    return _build(entries, meta.get("layout", ""), None, meta.get("layout_robots"))


#: The comment lines of files written before the ``layout`` / ``layout_robots`` columns.
_COMMENT_KEYS = {"layout": "layout", "robots": "layout_robots"}


def _comment_meta(comments: tuple[str, ...]) -> list[tuple[str, str, str]]:
    """The ``# layout: NAME`` and ``# robots: N`` comments as (column, text, where).

    An empty ``# layout:`` names no layout, like an empty ``layout`` cell.
    """
    found = []
    for comment in comments:
        key, sep, value = comment.partition(":")
        column = _COMMENT_KEYS.get(key.strip())
        if sep and column and (value.strip() or column != "layout"):
            found.append((column, value.strip(), f"'#{comment.rstrip()}' comment"))
    return found


def _file_meta(found: list[tuple[str, str, str]], source: str) -> dict:
    """Fold (column, text, where) into ``{column: value}``; every place says the same."""
    meta: dict = {}
    first: dict = {}
    for key, text, where in found:
        value: str | int = text
        if key == "layout_robots":
            try:
                value = int(text)
            except ValueError:
                raise TargetsError(f"{where}: not a robot count: {text!r}", source) from None
            if value < 1:
                raise TargetsError(f"{where}: must be >= 1, got {text!r}", source)
        if key in meta and meta[key] != value:
            raise TargetsError(f"{where}: {text!r} differs from {first[key]}", source)
        meta.setdefault(key, value)
        first.setdefault(key, f"{text!r} ({where})")
    return meta


def load_targets(path: str | Path) -> Targets:
    """Read a targets file; ``.csv`` files as CSV, everything else as JSON.

    Raises
    ------
    TargetsError
        Missing, empty or malformed file, naming the file and the bad value.
    """
    path = Path(path)
    src = str(path)
    text = read_text(path, TargetsError)
    if path.suffix.lower() == ".csv":
        return parse_csv(text, src)
    return parse_json(text, src)


def save_targets(targets: Targets, path: str | Path) -> None:
    """Write targets as JSON (or CSV when ``path`` ends in ``.csv``), atomically."""
    path = Path(path)
    rows = []
    for rid, xy, ang in zip(targets.robot_ids.tolist(), targets.xy, targets.angles, strict=True):
        if np.isnan(ang[0]):
            rows.append({"robot": rid, "x": round(float(xy[0]), 9), "y": round(float(xy[1]), 9)})
        else:
            rows.append(
                {
                    "robot": rid,
                    "alpha": round(math.degrees(ang[0]), 9),
                    "beta": round(math.degrees(ang[1]), 9),
                }
            )
    for row, fiber in zip(rows, targets.fibers, strict=False):
        if fiber:
            row["fiber"] = fiber
    write_target_rows(rows, path, targets.layout_name, targets.layout_robots, targets.seed)


def write_target_rows(
    rows: list[dict],
    path: str | Path,
    layout_name: str = "",
    layout_robots: int | None = None,
    seed: int | None = None,
) -> None:
    """Write target rows (dicts with ``robot`` and ``x, y`` or ``alpha, beta`` in degrees,
    optionally ``fiber`` and ``catalog_id``) as a targets file, atomically.

    CSV when ``path`` ends in ``.csv``, JSON otherwise. The CSV is a plain table that
    ``csv.DictReader`` and ``pandas.read_csv`` read as it is: a header line, no
    comment lines, the columns in the documented order; the layout's name and robot
    count, when known, fill the ``layout`` and ``layout_robots`` columns of every row.
    """
    path = Path(path)
    if path.suffix.lower() == ".csv":
        buf = io.StringIO()
        cols = ["robot", "x", "y", "alpha", "beta"]
        cols += [c for c in ("fiber", "catalog_id") if any(c in r for r in rows)]
        file_cells = {}
        if layout_name:
            file_cells["layout"] = layout_name
        if layout_robots is not None:
            file_cells["layout_robots"] = int(layout_robots)
        writer = csv.DictWriter(buf, fieldnames=cols + list(file_cells), lineterminator="\n")
        writer.writeheader()
        writer.writerows({**row, **file_cells} for row in rows)
        text = buf.getvalue()
    else:
        doc = {
            "format": FORMAT,
            "version": VERSION,
            "units": {"length": "mm", "angle": "deg"},
            "layout": layout_name,
            "targets": rows,
        }
        if layout_robots is not None:
            doc["robots"] = int(layout_robots)
        if seed is not None:
            doc["seed"] = seed
        text = json.dumps(doc, indent=1) + "\n"
    try:
        write_text_atomic(path, text)
    except OSError as exc:
        raise TargetsError(f"cannot write: {exc.strerror or exc}", str(path)) from None
