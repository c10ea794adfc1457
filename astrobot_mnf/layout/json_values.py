"""Reading JSON values of a layout file: kinds, numbers, angle pairs, unknown keys.

Each check raises :class:`~astrobot_mnf.errors.LayoutError` naming the JSON path of
the bad value (``$.robots[3].x``) and the value.
"""

from __future__ import annotations

import math
from typing import Any

from astrobot_mnf.errors import LayoutError


def kind_of(v: Any) -> str:
    return {
        dict: "an object",
        list: "a list",
        str: "a string",
        bool: "a boolean",
        type(None): "null",
    }.get(type(v), type(v).__name__)


def reject_unknown(d: dict, allowed: set, path: str) -> None:
    extra = sorted(set(d) - allowed)
    if extra:
        raise LayoutError(f"{path}.{extra[0]}: unknown key (allowed: {', '.join(sorted(allowed))})")


def number(v: Any, path: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise LayoutError(f"{path}: expected a number, got {v!r}")
    if not math.isfinite(v):
        raise LayoutError(f"{path}: must be finite, got {v!r}")
    return float(v)


def deg_pair(v: Any, path: str) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2:
        raise LayoutError(f"{path}: expected a list of two angles in degrees, got {v!r}")
    a, b = (number(x, f"{path}[{k}]") for k, x in enumerate(v))
    return math.radians(a), math.radians(b)


def opt_number(d: dict, key: str, path: str, limit: float | None = None) -> float | None:
    v = d.get(key)
    if v is None:
        return None
    value = number(v, f"{path}.{key}")
    if limit is not None and abs(value) > limit:
        raise LayoutError(f"{path}.{key}: {value:g} mm is out of range (at most {limit:g} mm)")
    return value


def opt_string(d: dict, key: str, path: str) -> str | None:
    v = d.get(key)
    if v is not None and not isinstance(v, str):
        raise LayoutError(f"{path}.{key}: expected a string, got {v!r}")
    return v
