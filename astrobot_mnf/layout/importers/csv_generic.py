"""Import any two-arm instrument from a CSV of robots (and one of fiducials).

Robots CSV: one row per robot. Columns (lengths in mm, angles in degrees):

================================  ========  ============================================
column                            required  meaning (default)
================================  ========  ============================================
``id``                            yes       integer robot id
``x``, ``y``                      yes       alpha axis position in the focal plane
``alpha_len``, ``beta_len``       yes       alpha arm; elbow to (default) fiber
``hole``                          no        hole name
``orientation``                   no        direction of alpha = 0 (0)
``alpha_min``, ``alpha_max``      no        alpha range (0, 360)
``beta_min``, ``beta_max``        no        beta range (0, 180)
``fold_alpha``, ``fold_beta``     no        folded pose (0, 180)
``beta_collision_start/end``      no        beta capsule along the arm from the elbow
``beta_collision_radius``         no        (from ``beta_collision=`` when absent)
``alpha_collision_start/end``     no        alpha capsule from the base (none)
``alpha_collision_radius``        no
``offline``                       no        true/false, 1/0 (false)
``offline_alpha/beta``            no        pose of an offline robot (its fold)
``fiber_NAME_x``, ``fiber_NAME_y`` no       fiber NAME's offset in the beta-arm frame;
                                            an empty pair: the robot lacks that fiber
================================  ========  ============================================

Fiducials CSV: ``id``, ``x``, ``y`` and ``radius`` (or ``fiducial_radius=``).
Unknown columns are errors (a misspelt column would otherwise be silently ignored).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from astrobot_mnf.errors import LayoutError
from astrobot_mnf.layout.importers.table import Row, Table, read_table
from astrobot_mnf.layout.model import Capsule, Layout, Obstacle, Robot

_REQUIRED = ("id", "x", "y", "alpha_len", "beta_len")
_OPTIONAL = {
    "hole",
    "orientation",
    "alpha_min",
    "alpha_max",
    "beta_min",
    "beta_max",
    "fold_alpha",
    "fold_beta",
    "offline",
    "offline_alpha",
    "offline_beta",
}
_CAPSULE = ("start", "end", "radius")
_FIBER = re.compile(r"^fiber_(?P<name>.+)_(?P<axis>[xy])$")


def import_csv(
    robots: str | Path,
    fiducials: str | Path | None = None,
    *,
    beta_collision: tuple[float, float, float] | None = None,
    fiducial_radius: float | None = None,
    field_radius: float | None = None,
    name: str = "",
    description: str = "",
) -> Layout:
    """Build a layout from a robots CSV and an optional fiducials CSV.

    Parameters
    ----------
    robots : str or Path
        Robots CSV (columns in the module docstring).
    fiducials : str or Path or None
        Fiducials CSV.
    beta_collision : tuple of float or None
        ``(start, end, radius)`` (mm) of the beta capsule for rows without the
        ``beta_collision_*`` columns.
    fiducial_radius : float or None
        Radius (mm) for fiducial rows without a ``radius`` cell.
    field_radius : float or None
        Circular field boundary (mm), if any.
    name, description : str
        Stored in the layout.

    Returns
    -------
    Layout

    Raises
    ------
    LayoutError
        Naming the file, line and column of the first bad cell, or the layout rule
        (overlapping bases, fold outside the limits, ...) that the result breaks.
    """
    table = read_table(robots)
    table.require(*_REQUIRED)
    fiber_names = _check_columns(table)
    out = [_robot(row, fiber_names, beta_collision) for row in table.rows]
    if not out:
        raise LayoutError("no robot rows", table.source)
    fids = _fiducials(read_table(fiducials), fiducial_radius) if fiducials is not None else []
    try:
        return Layout(
            robots=tuple(out),
            obstacles=tuple(fids),
            field_radius=field_radius,
            name=name,
            description=description,
        )
    except LayoutError as exc:
        raise LayoutError(f"imported layout is invalid: {exc.detail}", table.source) from None


def _check_columns(table: Table) -> list[str]:
    """Fiber names from the ``fiber_NAME_x/y`` columns; unknown columns are errors."""
    known = set(_REQUIRED) | _OPTIONAL | {"", *_capsule_columns("beta"), *_capsule_columns("alpha")}
    fibers: dict[str, set] = {}
    for col in table.columns:
        m = _FIBER.match(col)
        if m:
            fibers.setdefault(m["name"], set()).add(m["axis"])
        elif col not in known:
            raise LayoutError(f"header: unknown column {col!r}", table.source)
    for fname, axes in fibers.items():
        if axes != {"x", "y"}:
            missing = ({"x", "y"} - axes).pop()
            raise LayoutError(f"header: missing column fiber_{fname}_{missing}", table.source)
    return sorted(fibers)


def _capsule_columns(arm: str) -> list[str]:
    return [f"{arm}_collision_{c}" for c in _CAPSULE]


def _capsule(row: Row, arm: str, fallback) -> Capsule | None:
    cols = _capsule_columns(arm)
    present = [row.has(c) for c in cols]
    if not any(present):
        if fallback is None:
            return None
        return Capsule(*(float(v) for v in fallback))
    if not all(present):
        missing = cols[present.index(False)]
        raise LayoutError(f"line {row.line}, column {missing}: empty cell", row.source)
    try:
        return Capsule(*(row.num(c) for c in cols))
    except LayoutError as exc:
        raise LayoutError(f"line {row.line}, {arm} capsule: {exc.detail}", row.source) from None


def _robot(row: Row, fiber_names: list[str], beta_fallback) -> Robot:
    rad = math.radians
    beta_cap = _capsule(row, "beta", beta_fallback)
    if beta_cap is None:
        raise LayoutError(
            f"line {row.line}: no beta collision capsule (give the beta_collision_start, "
            "_end, _radius columns or --beta-collision START END RADIUS)",
            row.source,
        )
    fibers = []
    for fname in fiber_names:
        cx, cy = f"fiber_{fname}_x", f"fiber_{fname}_y"
        if row.has(cx) != row.has(cy):
            missing = cy if row.has(cx) else cx
            raise LayoutError(f"line {row.line}, column {missing}: empty cell", row.source)
        if row.has(cx):
            fibers.append((fname, row.num(cx), row.num(cy)))
    offline = row.flag("offline")
    off_angles = None
    if row.has("offline_alpha") or row.has("offline_beta"):
        off_angles = (rad(row.num("offline_alpha")), rad(row.num("offline_beta")))
    try:
        return Robot(
            id=row.integer("id"),
            x=row.num("x"),
            y=row.num("y"),
            hole=row.text("hole") if row.has("hole") else None,
            orientation=rad(row.num("orientation", 0.0)),
            alpha_len=row.num("alpha_len"),
            beta_len=row.num("beta_len"),
            alpha_limits=(rad(row.num("alpha_min", 0.0)), rad(row.num("alpha_max", 360.0))),
            beta_limits=(rad(row.num("beta_min", 0.0)), rad(row.num("beta_max", 180.0))),
            fold=(rad(row.num("fold_alpha", 0.0)), rad(row.num("fold_beta", 180.0))),
            beta_collision=beta_cap,
            alpha_collision=_capsule(row, "alpha", None),
            offline=offline,
            offline_angles=off_angles,
            fibers=tuple(fibers),
        )
    except LayoutError as exc:
        raise LayoutError(f"line {row.line}: {exc.detail}", row.source) from None


def _fiducials(table: Table, radius: float | None) -> list[Obstacle]:
    table.require("id", "x", "y")
    for col in table.columns:
        if col not in ("", "id", "x", "y", "radius"):
            raise LayoutError(f"header: unknown column {col!r}", table.source)
    out = []
    for row in table.rows:
        if not row.has("radius") and radius is None:
            raise LayoutError(
                f"line {row.line}, column radius: empty (or give --fiducial-radius)", row.source
            )
        r = row.num("radius", radius)
        try:
            out.append(Obstacle.disc(row.integer("id"), row.num("x"), row.num("y"), r))
        except LayoutError as exc:
            raise LayoutError(f"line {row.line}: {exc.detail}", row.source) from None
    return out
