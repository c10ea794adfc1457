"""Import the SDSS-V focal plane ("wok") from its published tables.

The tables are those of sdss-kaiju (``python/kaiju/etc/`` of the sdss-kaiju 1.4.1
sdist; BSD 3-Clause, copyright (c) 2017 SDSS): ``positionerTable.csv`` (one row per
robot: positioner id, hole, alpha arm length, fiber offsets, calibration offsets),
``wokCoords.csv`` (one row per hole: type, position and the hole's ``i, j, k``
frame) and ``fiducialCoords.csv`` (fixed fiducials). The conventions below are read
from kaiju's sources (``robotGrid.py`` ``_load_from_tables`` and ``addRobot``,
``src/conv.cpp`` ``positionerToTangent`` / ``tangentToWok``) and coordio's defaults.

Frames
------
kaiju puts a fiber at beta-arm-frame offset ``(bx, by)`` at the hole's tangent-plane
position ``t = a (cos A, sin A) + r (cos B, sin B)`` with ``A = alpha + alphaOffset``,
``B = alpha + beta + atan2(by, bx) + betaOffset + alphaOffset`` and ``r = hypot(bx, by)``;
the wok position is ``hole + (t_x + dx) i + (t_y + dy) j + H k`` (``H`` = 143.1 mm,
the fiber height above the wok). So in the wok's x, y plane each robot is one of our
robots with

- base = ``(xWok, yWok) + dx i_xy + dy j_xy + H k_xy``,
- orientation = ``atan2(iy, ix) + alphaOffset``: alpha = 0 along the hole's ``i`` axis,
  alpha and beta in the instrument's own degrees,
- fibers = the offsets ``metX/metY`` (metrology), ``apX/apY`` (APOGEE, only where the
  hole type contains "Apogee", as kaiju's ``hasApogee``), ``bossX/bossY`` (BOSS),
- science fibers: ``boss`` and ``apogee`` (:data:`SCIENCE_FIBERS`); ``metrology`` is not,
- no robot regions: the tables name no spectrograph or petal (``apSpecID`` and
  ``bossSpecID`` are per-fiber slit indices, all distinct),
- plate scale: :data:`APO_PLATE_SCALE` (the tables give none),
- ``beta_len`` = ``hypot(metX, metY)`` (the metrology fiber; on the beta axis in the
  shipped table), ``alpha_len`` = ``alphaArmLen``.

This is exact for a flat wok (``k`` = +z, as in the shipped ``flatNominal`` wok). On
a curved wok the x, y projection of a tilted hole frame is not a rotation; the error
is at most ``reach * (1 - cos(tilt))`` (0.09 mm for 5 deg) and the largest tilt is
noted in the layout description.

Collision geometry (kaiju's defaults)
-------------------------------------
Beta capsule from the beta axis to ``BETA_LEN - (sqrt(b^2 + (0.6/2)^2) - 0.55)``
(``BETA_LEN`` = 16.2 mm, coordio; ``b`` = collision buffer 2 mm, the capsule radius;
0.6 mm flat tip, 0.55 mm "corner protection"): 14.7276 mm. Fiducials: 3 mm (the
buffer ``_load_from_tables`` gives them). The six GFA cameras (segments hard-coded
in ``_load_from_tables``, buffer 3 mm) become segment obstacles of that radius
(see :func:`gfa_obstacles`). The alpha arm is not a collision shape.

Forbidden joint region (kaiju's "fiducial watch")
-------------------------------------------------
kaiju tags the robots that have a fiducial "down and right" of them (robot
``fiducialWatch``, set in ``_load_from_tables``) and never lets such a robot stand at
``beta < 41.2853 - 1.3085 alpha`` (deg; ``src/robotGrid.cpp``, constants ``fwC0``,
``fwC1``, checked with the fiducial collisions). The robots are found from the
``row``/``col`` columns of ``fiducialCoords.csv``: a fiducial at row ``r``, column ``c``
tags hole ``R{r+1}C{c-1}`` when ``r + 1 > 0`` (written ``R+..``) and ``R{r+1}C{c}``
otherwise (the column shift of the positive rows is kaiju's, its comment calls it a
probable bug of the table). :func:`fiducial_watch_holes` repeats that rule and the
tagged robots get :data:`FIDUCIAL_WATCH` as their forbidden region.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.errors import LayoutError
from astrobot_mnf.layout.importers.table import Row, Table, read_table
from astrobot_mnf.layout.model import Capsule, JointRegion, Layout, Obstacle, Robot

#: coordio.defaults.BETA_LEN: beta axis to the flat top edge of the beta arm (mm).
BETA_LEN = 16.2
#: coordio.defaults.POSITIONER_HEIGHT: fiber height above the wok surface (mm).
POSITIONER_HEIGHT = 143.1
#: kaiju ``_load_from_tables``: robot collision buffer (capsule radius, mm).
ROBOT_BUFFER = 2.0
#: kaiju ``_load_from_tables``: fiducial collision buffer (mm).
FIDUCIAL_BUFFER = 3.0
#: kaiju ``_load_from_tables``: GFA collision buffer (mm).
GFA_BUFFER = 3.0
#: kaiju ``addRobot``: flat length of the beta arm tip and the corner protection (mm).
TIP_FLAT, CORNER_PROTECTION = 0.6, 0.55
#: GFA collision segments (wok x, y in mm), hard-coded in kaiju ``_load_from_tables``.
GFA_SEGMENTS = (
    ((-267.49, 89.15), (-210.95, 187.08)),
    ((-56.54, 276.23), (56.54, 276.23)),
    ((210.95, 187.07), (267.49, 89.15)),
    ((267.49, -89.15), (210.95, -187.08)),
    ((56.54, -276.23), (-56.54, -276.23)),
    ((-210.95, -187.07), (-267.49, -89.15)),
)
#: Hole types that hold no robot.
NOT_ROBOTS = ("Fiducial", "GFA")
#: Fiber name -> the positionerTable columns of its beta-arm-frame offset.
FIBER_COLUMNS = {
    "metrology": ("metX", "metY"),
    "apogee": ("apX", "apY"),
    "boss": ("bossX", "bossY"),
}
#: The fibers that observe catalog targets; the metrology fiber only back-illuminates.
SCIENCE_FIBERS = ("apogee", "boss")
#: The SDSS 2.5-m telescope (APO) plate scale, 217.7358 mm/deg, in mm/arcsec: the
#: tables give none; a first-order scale without the wok's distortion terms.
APO_PLATE_SCALE = 217.7358 / 3600.0
_POS_COLUMNS = ("positionerID", "holeID", "alphaArmLen", "metX", "metY", "bossX", "bossY")
_WOK_COLUMNS = ("holeID", "holeType", "xWok", "yWok", "ix", "iy", "iz", "jx", "jy", "jz")
_WOK_COLUMNS += ("kx", "ky", "kz")
_GFA_ID_BASE = 1000
#: kaiju ``src/robotGrid.cpp`` (``fwC0``, ``fwC1``): ``beta < 41.2853 - 1.3085 alpha``
#: (deg) is forbidden for the robots it tags, as ``1.3085 alpha + beta < 41.2853``.
FIDUCIAL_WATCH = JointRegion(half_planes=((1.3085, 1.0, math.radians(41.2853)),))


def collision_end(buffer: float = ROBOT_BUFFER) -> float:
    """kaiju's default beta collision segment end (mm from the beta axis) for ``buffer``."""
    return BETA_LEN - (float(nm.hypot(buffer, TIP_FLAT / 2)) - CORNER_PROTECTION)


def gfa_obstacles(radius: float = GFA_BUFFER) -> list[Obstacle]:
    """kaiju's six GFA collision segments as segment obstacles of ``radius`` (mm).

    GFA ``g`` (0-5, in :data:`GFA_SEGMENTS` order) has id ``1000 (g + 1)`` and kind
    ``gfa``.
    """
    return [
        Obstacle.segment(_GFA_ID_BASE * (g + 1), p0, p1, radius, kind="gfa")
        for g, (p0, p1) in enumerate(GFA_SEGMENTS)
    ]


def import_sdss_v(
    positioners: str | Path,
    wok: str | Path,
    fiducials: str | Path | None = None,
    *,
    site: str | None = None,
    beta_limits: tuple[float, float] = (0.0, 180.0),
    collision_buffer: float = ROBOT_BUFFER,
    fiducial_radius: float = FIDUCIAL_BUFFER,
    gfa: bool = True,
    fiducial_watch: bool = True,
    name: str = "sdss-v-wok",
) -> Layout:
    """Build a layout from the SDSS-V positioner, wok and fiducial tables.

    Parameters
    ----------
    positioners, wok : str or Path
        ``positionerTable.csv`` and ``wokCoords.csv``.
    fiducials : str or Path or None
        ``fiducialCoords.csv``; ``None`` for no fiducials.
    site : str or None
        Which wok to take when the tables hold several: rows are kept whose
        ``site`` column (or, without one, ``wokID`` column) equals ``site``.
        ``None`` is fine when the tables hold one wok (the kaiju 1.4.1 tables hold
        only ``flatNominal``); with several it is an error naming them.
    beta_limits : tuple of float
        Beta range (deg). kaiju's inverse kinematics (right-handed) gives beta in
        [0, 180] and its path generator clips both joints to [0, 360]; the default
        keeps targets on kaiju's branch. Alpha is [0, 360] and the fold (0, 180),
        as in kaiju.
    collision_buffer : float
        Beta capsule radius (mm); the capsule end follows kaiju's formula.
    fiducial_radius : float
        Fiducial collision radius (mm).
    gfa : bool
        Add kaiju's six GFA segments as segment obstacles (:func:`gfa_obstacles`).
    fiducial_watch : bool
        Give the robots kaiju tags from the fiducial table's rows and columns
        (:func:`fiducial_watch_holes`) the forbidden region :data:`FIDUCIAL_WATCH`.
    name : str
        Layout name.

    Returns
    -------
    Layout
        Robot ids are the positioner ids, ``hole`` the hole ids.

    Raises
    ------
    LayoutError
        A missing column, a bad cell, a positioner whose hole is unknown or holds
        no robot, a non-zero ``betaOffset``, a left-handed hole frame, or tables
        with several woks and no ``site``.
    """
    pos = read_table(positioners)
    holes = read_table(wok)
    pos.require(*_POS_COLUMNS)
    holes.require(*_WOK_COLUMNS)
    pos_rows, chosen = _select_site(pos, site)
    hole_rows, _ = _select_site(holes, site if site is not None else chosen)
    by_hole = _index_holes(hole_rows, holes.source)
    fold = (0.0, math.pi)
    limits = (math.radians(beta_limits[0]), math.radians(beta_limits[1]))
    capsule = Capsule(0.0, collision_end(collision_buffer), collision_buffer)
    fid_rows: list[Row] = []
    fids: list[Obstacle] = []
    if fiducials is not None:
        fid_table = read_table(fiducials)
        fid_rows = _fiducial_rows(fid_table, site if site is not None else chosen)
        fids = _fiducials(fid_rows, fid_table.source, fiducial_radius)
    watched = fiducial_watch_holes(fid_rows) if fiducial_watch else set()
    robots, tilts = [], []
    for row in pos_rows:
        robot, tilt = _robot(row, by_hole, capsule, limits, fold, watched)
        robots.append(robot)
        tilts.append(tilt)
    if not robots:
        raise LayoutError("no positioner rows", pos.source)
    n_fid = len(fids)
    n_watch = sum(1 for r in robots if r.forbidden)
    if gfa:
        fids += gfa_obstacles()
    description = (
        f"SDSS-V focal plane, wok {chosen or 'of the tables'}, imported from the sdss-kaiju "
        f"1.4.1 tables (BSD 3-Clause, (c) 2017 SDSS): {len(robots)} robots, {n_fid} fiducials"
        f"{', 6 GFA segments' if gfa else ''}; kaiju collision defaults "
        f"(beta capsule 0-{capsule.end:.4f} mm, radius {collision_buffer:g} mm; fiducials "
        f"{fiducial_radius:g} mm); largest hole tilt {max(tilts):.3g} deg"
        + (
            f"; kaiju's fiducial watch: beta < 41.2853 - 1.3085 alpha forbidden for {n_watch} "
            "robots"
            if n_watch
            else ""
        )
    )
    try:
        return Layout(
            robots=tuple(robots),
            obstacles=tuple(fids),
            name=name,
            description=description,
            science_fibers=SCIENCE_FIBERS,
            plate_scale=APO_PLATE_SCALE,
        )
    except LayoutError as exc:
        raise LayoutError(f"imported layout is invalid: {exc.detail}", pos.source) from None


def _select_site(table: Table, site: str | None) -> tuple[list[Row], str | None]:
    """Rows of one wok: filter on ``site`` (or ``wokID``) where the table has it."""
    col = "site" if "site" in table.columns else ("wokID" if "wokID" in table.columns else None)
    if col is None:
        return list(table.rows), site
    values = sorted({r.cells.get(col, "").strip() for r in table.rows})
    if site is None:
        if len(values) > 1:
            raise LayoutError(
                f"column {col}: the table holds several woks ({', '.join(values)}); choose "
                "one with --site",
                table.source,
            )
        return list(table.rows), values[0] if values else None
    rows = [r for r in table.rows if r.cells.get(col, "").strip() == site]
    if not rows:
        raise LayoutError(
            f"column {col}: no rows for site {site!r} (have: {', '.join(values)})", table.source
        )
    return rows, site


def _index_holes(rows: list[Row], source: str) -> dict[str, Row]:
    out: dict[str, Row] = {}
    for row in rows:
        hole = row.text("holeID")
        if hole in out:
            raise LayoutError(f"line {row.line}, column holeID: duplicate hole {hole!r}", source)
        out[hole] = row
    return out


def _frame(h: Row) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    i, j, k = (np.array([h.num(f"{a}{c}") for c in "xyz"]) for a in "ijk")
    frame = np.stack([i, j, k])
    gram = np.sum(frame[:, None, :] * frame[None, :, :], axis=2)  # no BLAS: see numerics
    if not np.allclose(gram, np.eye(3), atol=1e-6):
        raise LayoutError(
            f"line {h.line}: hole {h.text('holeID')}: i, j, k are not orthonormal", h.source
        )
    if np.sum(np.cross(i, j) * k) <= 0 or k[2] <= 0:
        raise LayoutError(
            f"line {h.line}: hole {h.text('holeID')}: left-handed or downward hole frame "
            "(alpha would turn clockwise in the wok x, y plane; not supported)",
            h.source,
        )
    return i, j, k


def _robot(row: Row, by_hole, capsule, beta_limits, fold, watched) -> tuple[Robot, float]:
    hole_id = row.text("holeID")
    where = f"line {row.line}: positioner {row.text('positionerID')}"
    if hole_id not in by_hole:
        raise LayoutError(f"{where}: hole {hole_id!r} is not in the wok table", row.source)
    h = by_hole[hole_id]
    kind = h.text("holeType")
    if kind in NOT_ROBOTS:
        raise LayoutError(f"{where}: hole {hole_id} is a {kind} hole, not a robot", row.source)
    if row.num("betaOffset", 0.0) != 0.0:
        raise LayoutError(
            f"{where}: betaOffset {row.num('betaOffset')} is not supported (the beta "
            "collision segment must lie on the beta arm axis of the model)",
            row.source,
        )
    i, j, k = _frame(h)
    dx, dy = row.num("dx", 0.0), row.num("dy", 0.0)
    base = np.array([h.num("xWok"), h.num("yWok")]) + dx * i[:2] + dy * j[:2]
    base = base + POSITIONER_HEIGHT * k[:2]
    orientation = float(nm.arctan2(i[1], i[0])) + math.radians(row.num("alphaOffset", 0.0))
    carried = ["metrology", "boss"] + (["apogee"] if "Apogee" in kind else [])
    fibers = tuple(
        (f, row.num(FIBER_COLUMNS[f][0]), row.num(FIBER_COLUMNS[f][1])) for f in sorted(carried)
    )
    try:
        robot = Robot(
            id=row.integer("positionerID"),
            x=float(base[0]),
            y=float(base[1]),
            hole=hole_id,
            orientation=math.remainder(orientation, 2 * math.pi),
            alpha_len=row.num("alphaArmLen"),
            beta_len=float(nm.hypot(row.num("metX"), row.num("metY"))),
            alpha_limits=(0.0, 2 * math.pi),
            beta_limits=beta_limits,
            fold=fold,
            beta_collision=capsule,
            fibers=fibers,
            forbidden=(FIDUCIAL_WATCH,) if hole_id in watched else (),
        )
    except LayoutError as exc:
        raise LayoutError(f"{where}: {exc.detail}", row.source) from None
    return robot, math.degrees(float(nm.arccos(min(1.0, k[2]))))


def fiducial_watch_holes(rows: list[Row]) -> set[str]:
    """The holes kaiju's ``_load_from_tables`` tags ``fiducialWatch`` (module docstring).

    Parameters
    ----------
    rows : list of Row
        Rows of ``fiducialCoords.csv``; rows without a ``row`` or ``col`` cell (the
        outer fiducials) tag nothing.
    """
    out = set()
    for fid in rows:
        if not (fid.has("row") and fid.has("col")):
            continue
        p_row = int(fid.num("row") + 1)
        p_col = int(fid.num("col") - 1) if p_row > 0 else int(fid.num("col"))
        out.add(f"R{'+' if p_row > 0 else ''}{p_row}C{p_col}")
    return out


def _fiducial_rows(table: Table, site: str | None) -> list[Row]:
    table.require("id", "xWok", "yWok")
    return _select_site(table, site)[0] if site is not None else list(table.rows)


def _fiducials(rows: list[Row], source: str, radius: float) -> list[Obstacle]:
    out = []
    for row in rows:
        raw = row.text("id")
        try:
            fid = int(raw.lstrip("F"))
        except ValueError:
            raise LayoutError(
                f"line {row.line}, column id: expected F<number>, got {raw!r}", source
            ) from None
        out.append(Obstacle.disc(fid, row.num("xWok"), row.num("yWok"), radius))
    return out
