"""Layout JSON format, version 1: load, validate, save.

The format is documented in ``docs/formats.md`` and described by the JSON Schema
``astrobot_mnf/schemas/layout-v1.schema.json``. Every error names the JSON path
of the bad value (``$.robots[3].alpha_len``) and the value itself.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from astrobot_mnf.atomic import write_text_atomic
from astrobot_mnf.errors import InputError, LayoutError
from astrobot_mnf.layout import survey_keys
from astrobot_mnf.layout.json_values import (
    deg_pair,
    kind_of,
    number,
    opt_number,
    opt_string,
    reject_unknown,
)
from astrobot_mnf.layout.model import Capsule, Layout, Robot
from astrobot_mnf.layout.obstacles import obstacle_from_json
from astrobot_mnf.layout.parts import MAX_COORD_MM, MAX_LENGTH_MM, MOTION_LIMITS
from astrobot_mnf.layout.regions import regions_from_json, regions_to_json
from astrobot_mnf.validation import parse_json, read_text

FORMAT = "astrobot-mnf-layout"
VERSION = 1
UNITS = {"length": "mm", "angle": "deg"}
#: The widest joint range (deg), with the model's 1e-9 rad tolerance.
_MAX_RANGE_DEG = 360.0 + math.degrees(1e-9)

_TOP_KEYS = {
    "format",
    "version",
    "units",
    "name",
    "description",
    "pitch",
    "field_radius",
    "robot_defaults",
    "robots",
    "obstacles",
    "fiducials",
    "science_fibers",
    "plate_scale",
    "distortion",
}
_ROBOT_KEYS = {
    "id",
    "hole",
    "x",
    "y",
    "orientation",
    "alpha_len",
    "beta_len",
    "alpha_limits",
    "beta_limits",
    "fold",
    "beta_collision",
    "alpha_collision",
    "offline",
    "offline_angles",
    "fibers",
    "region",
    "forbidden",
    *MOTION_LIMITS,
}
_DEFAULT_KEYS = _ROBOT_KEYS - {"id", "hole", "x", "y"}
_REQUIRED_ROBOT = (
    "id",
    "x",
    "y",
    "alpha_len",
    "beta_len",
    "alpha_limits",
    "beta_limits",
    "fold",
    "beta_collision",
)
_CAPSULE_KEYS = {"start", "end", "radius"}
_OPTIONAL_DEFAULTS: dict[str, Any] = {
    "orientation": 0.0,
    "alpha_collision": None,
    "hole": None,
    "offline": False,
    "offline_angles": None,
    "fibers": None,
    "region": None,
    "forbidden": None,
    **dict.fromkeys(MOTION_LIMITS),
}


def load_layout(path: str | Path) -> Layout:
    """Read and validate a layout JSON file.

    Parameters
    ----------
    path : str or Path
        File to read.

    Returns
    -------
    Layout

    Raises
    ------
    LayoutError
        Missing, empty, unreadable or malformed file, or an invalid layout; the
        message names the file, the JSON path and the bad value.
    """
    src = str(path)
    text = read_text(path, LayoutError)
    doc = parse_json(text, src, LayoutError)
    try:
        return layout_from_dict(doc)
    except InputError as exc:
        raise LayoutError(exc.detail, src) from None


def layout_from_dict(doc: Any) -> Layout:
    """Build a :class:`Layout` from a parsed JSON document (version 1).

    Raises
    ------
    LayoutError
        With the JSON path of the first invalid value.
    """
    if not isinstance(doc, dict):
        raise LayoutError(f"$: expected a JSON object, got {kind_of(doc)}")
    reject_unknown(doc, _TOP_KEYS, "$")
    fmt = doc.get("format")
    if fmt != FORMAT:
        raise LayoutError(f"$.format: expected {FORMAT!r}, got {fmt!r}")
    ver = doc.get("version")
    if ver != VERSION or isinstance(ver, bool):
        raise LayoutError(f"$.version: unsupported version {ver!r} (this reader knows {VERSION})")
    units = doc.get("units", UNITS)
    if units != UNITS:
        raise LayoutError(f"$.units: only {UNITS} is supported, got {units!r}")
    name = opt_string(doc, "name", "$")
    description = opt_string(doc, "description", "$")
    pitch = opt_number(doc, "pitch", "$", MAX_LENGTH_MM)
    field_radius = opt_number(doc, "field_radius", "$", MAX_COORD_MM)
    sky = survey_keys.read(doc)

    defaults = doc.get("robot_defaults", {})
    if not isinstance(defaults, dict):
        raise LayoutError(f"$.robot_defaults: expected an object, got {kind_of(defaults)}")
    reject_unknown(defaults, _DEFAULT_KEYS, "$.robot_defaults")

    if "robots" not in doc:
        raise LayoutError("$.robots: missing (a layout needs a list of robots)")
    robots_raw = doc["robots"]
    if not isinstance(robots_raw, list):
        raise LayoutError(f"$.robots: expected a list, got {kind_of(robots_raw)}")
    if not robots_raw:
        raise LayoutError("$.robots: empty list (a layout needs at least one robot)")
    memo: dict = {}  # values taken from robot_defaults, read once for all robots
    robots = [_robot(entry, defaults, f"$.robots[{k}]", memo) for k, entry in enumerate(robots_raw)]

    obstacles = []
    # "fiducials" is the name older files use for the same list (discs without a kind)
    for key in ("obstacles", "fiducials"):
        raw = doc.get(key, [])
        if not isinstance(raw, list):
            raise LayoutError(f"$.{key}: expected a list, got {kind_of(raw)}")
        obstacles += [obstacle_from_json(e, f"$.{key}[{k}]") for k, e in enumerate(raw)]

    try:
        return Layout(
            robots=tuple(robots),
            obstacles=tuple(obstacles),
            field_radius=field_radius,
            name=name or "",
            description=description or "",
            pitch=pitch,
            **sky,
        )
    except LayoutError as exc:
        raise LayoutError(f"$.{exc.detail}") from None


def _robot(entry: Any, defaults: dict, path: str, memo: dict | None = None) -> Robot:
    if not isinstance(entry, dict):
        raise LayoutError(f"{path}: expected an object, got {kind_of(entry)}")
    reject_unknown(entry, _ROBOT_KEYS, path)
    merged = {**_OPTIONAL_DEFAULTS, **defaults, **entry}
    for key in _REQUIRED_ROBOT:
        if key not in merged:
            raise LayoutError(f"{path}.{key}: missing (not in the robot nor in robot_defaults)")

    def where(key):
        return f"{path}.{key}" if key in entry else f"$.robot_defaults.{key}"

    rid = merged["id"]
    if isinstance(rid, bool) or not isinstance(rid, int):
        raise LayoutError(f"{path}.id: expected an integer, got {rid!r}")
    hole = merged["hole"]
    if hole is not None and not isinstance(hole, str):
        raise LayoutError(f"{path}.hole: expected a string, got {hole!r}")
    offline = merged["offline"]
    if not isinstance(offline, bool):
        raise LayoutError(f"{where('offline')}: expected true or false, got {offline!r}")
    memo = {} if memo is None else memo

    def read(key, parse):
        # a value of the robot's own is read here; one from the defaults (the same for
        # every robot, with the same error path) is read once and shared
        if key in entry:
            return parse(entry[key], f"{path}.{key}")
        if key not in memo:
            memo[key] = parse(merged[key], where(key))
        return memo[key]

    nums = {k: read(k, number) for k in ("x", "y", "orientation", "alpha_len", "beta_len")}
    pairs = {k: read(k, deg_pair) for k in ("alpha_limits", "beta_limits", "fold")}
    off_angles = merged["offline_angles"]
    if off_angles is not None:
        off_angles = read("offline_angles", deg_pair)
    _check_joint_ranges(merged, where)
    beta_cap = read("beta_collision", _capsule)
    alpha_cap = merged["alpha_collision"]
    if alpha_cap is not None:
        alpha_cap = read("alpha_collision", _capsule)
    fibers, forbidden = read("fibers", _fibers), read("forbidden", regions_from_json)
    limits = {k: read(k, number) for k in MOTION_LIMITS if merged[k] is not None}
    try:
        return Robot(
            id=rid,
            x=nums["x"],
            y=nums["y"],
            alpha_len=nums["alpha_len"],
            beta_len=nums["beta_len"],
            orientation=math.radians(nums["orientation"]),
            alpha_limits=pairs["alpha_limits"],
            beta_limits=pairs["beta_limits"],
            fold=pairs["fold"],
            beta_collision=beta_cap,
            alpha_collision=alpha_cap,
            hole=hole,
            offline=offline,
            offline_angles=off_angles,
            fibers=fibers,
            region=merged["region"],
            forbidden=forbidden,
            **limits,
        )
    except LayoutError as exc:
        key = exc.detail.split(":", 1)[0]
        raise LayoutError(
            f"{where(key) if key in _ROBOT_KEYS else path}:{exc.detail.split(':', 1)[1]}"
        ) from None


def _check_joint_ranges(merged: dict, where) -> None:
    """Joint ranges non-empty and at most 360 deg; the fold and offline angles inside."""
    for key in ("alpha_limits", "beta_limits"):
        lo, hi = merged[key]
        if hi <= lo:
            raise LayoutError(f"{where(key)}: empty joint range [{lo!r}, {hi!r}] (need min < max)")
        if hi - lo > _MAX_RANGE_DEG:  # in the file's degrees, not the model's radians
            raise LayoutError(f"{where(key)}: joint range [{lo!r}, {hi!r}] deg is over 360 deg")
    for key in ("fold", "offline_angles"):
        if merged[key] is None:
            continue
        (a, b), lim_a, lim_b = merged[key], merged["alpha_limits"], merged["beta_limits"]
        if not (lim_a[0] <= a <= lim_a[1] and lim_b[0] <= b <= lim_b[1]):
            raise LayoutError(
                f"{where(key)}: ({a!r}, {b!r}) deg is outside the joint limits "
                f"alpha {lim_a!r}, beta {lim_b!r}"
            )


def _fibers(raw: Any, path: str) -> tuple:
    """``{"name": [x, y], ...}`` (mm, beta-arm frame) -> ``((name, x, y), ...)``."""
    if raw is None:
        return ()
    if not isinstance(raw, dict):
        raise LayoutError(f"{path}: expected an object of name: [x, y], got {kind_of(raw)}")
    out = []
    for name, xy in raw.items():
        if not name.strip():
            raise LayoutError(f"{path}: a fiber name must not be empty")
        if not isinstance(xy, list) or len(xy) != 2:
            raise LayoutError(f"{path}.{name}: expected [x, y] in mm, got {xy!r}")
        fx, fy = (number(v, f"{path}.{name}[{k}]") for k, v in enumerate(xy))
        if fx == 0 and fy == 0:
            raise LayoutError(f"{path}.{name}: offset [0, 0] lies on the beta rotation axis")
        out.append((name, fx, fy))
    return tuple(out)


def _capsule(raw: Any, path: str) -> Capsule:
    if not isinstance(raw, dict):
        raise LayoutError(f"{path}: expected an object with start, end, radius, got {kind_of(raw)}")
    reject_unknown(raw, _CAPSULE_KEYS, path)
    for key in _CAPSULE_KEYS:
        if key not in raw:
            raise LayoutError(f"{path}.{key}: missing")
    vals = {k: number(raw[k], f"{path}.{k}") for k in _CAPSULE_KEYS}
    try:
        return Capsule(**vals)
    except LayoutError as exc:
        raise LayoutError(f"{path}.{exc.detail}") from None


def layout_to_dict(layout: Layout) -> dict:
    """Serialise a layout to a version-1 JSON document.

    Values shared by every robot are written once under ``robot_defaults``; each
    robot entry carries only its id, hole, position and what differs.
    """
    entries = [_robot_dict(r) for r in layout.robots]
    defaults = {}
    for key in sorted(_DEFAULT_KEYS):
        values = [e.get(key, _OPTIONAL_DEFAULTS.get(key)) for e in entries]
        first = values[0]
        if all(v == first for v in values):
            defaults[key] = first
            for e in entries:
                e.pop(key, None)
    doc: dict[str, Any] = {"format": FORMAT, "version": VERSION, "units": dict(UNITS)}
    if layout.name:
        doc["name"] = layout.name
    if layout.description:
        doc["description"] = layout.description
    if layout.pitch is not None:
        doc["pitch"] = layout.pitch
    if layout.field_radius is not None:
        doc["field_radius"] = layout.field_radius
    doc.update(survey_keys.write(layout))
    doc["robot_defaults"] = {
        k: v
        for k, v in defaults.items()
        if not (k in _OPTIONAL_DEFAULTS and v == _OPTIONAL_DEFAULTS[k])
    }
    doc["robots"] = entries
    # positions to 1e-6 mm as for robots; radii as given
    doc["obstacles"] = [
        {k: _r(v) if isinstance(v, float) and k != "radius" else v for k, v in o.to_json().items()}
        for o in layout.obstacles
    ]
    return doc


def _robot_dict(r: Robot) -> dict:
    d: dict[str, Any] = {"id": int(r.id)}
    if r.hole is not None:
        d["hole"] = r.hole
    d.update(
        x=_r(r.x),
        y=_r(r.y),
        orientation=_deg(r.orientation),
        alpha_len=r.alpha_len,
        beta_len=r.beta_len,
        alpha_limits=[_deg(v) for v in r.alpha_limits],
        beta_limits=[_deg(v) for v in r.beta_limits],
        fold=[_deg(v) for v in r.fold],
        beta_collision=_cap_dict(r.beta_collision),
        alpha_collision=_cap_dict(r.alpha_collision) if r.alpha_collision else None,
        offline=r.offline,
        offline_angles=[_deg(v) for v in r.offline_angles] if r.offline_angles else None,
        fibers={name: [fx, fy] for name, fx, fy in r.fibers} if r.fibers else None,
        region=r.region,
    )
    if r.forbidden:  # absent means none: only the robots with regions carry the key
        d["forbidden"] = regions_to_json(r.forbidden)
    d.update({k: getattr(r, k) for k in MOTION_LIMITS if getattr(r, k) is not None})
    return d


def _cap_dict(c: Capsule) -> dict:
    return {"start": c.start, "end": c.end, "radius": c.radius}


def save_layout(layout: Layout, path: str | Path) -> None:
    """Write ``layout`` as version-1 JSON, atomically (:mod:`astrobot_mnf.atomic`)."""
    write_text_atomic(path, json.dumps(layout_to_dict(layout), indent=1) + "\n")


# -- small validators ---------------------------------------------------------
def _r(v: float) -> float:
    return round(float(v), 6)


def _deg(v: float) -> float:
    return round(math.degrees(v), 9)
