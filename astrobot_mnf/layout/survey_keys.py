"""The layout keys a survey planner reads: science fibers, regions, plate scale.

``science_fibers`` (top level, a list of fiber names) says which named fibers
observe catalog targets (a robot's ``region`` is a robot key, read with the
others and validated by :class:`~astrobot_mnf.layout.parts.Robot`); ``plate_scale``
(mm/arcsec) and ``distortion`` (``[k1, k2, ...]``) turn tangent-plane positions
of an RA/Dec catalog into focal-plane millimetres. All optional; the format is
in ``docs/formats.md``.
"""

from __future__ import annotations

import math
from typing import Any

from astrobot_mnf.errors import LayoutError


def _number(v: Any, path: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise LayoutError(f"{path}: expected a finite number, got {v!r}")
    return float(v)


def read(doc: dict) -> dict:
    """The top-level keys as :class:`~astrobot_mnf.layout.model.Layout` arguments."""
    out: dict[str, Any] = {}
    if doc.get("plate_scale") is not None:
        out["plate_scale"] = _number(doc["plate_scale"], "$.plate_scale")
    names = doc.get("science_fibers")
    if names is not None:
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise LayoutError(f"$.science_fibers: expected a list of fiber names, got {names!r}")
        out["science_fibers"] = tuple(names)
    dist = doc.get("distortion", [])
    if not isinstance(dist, list):
        raise LayoutError(f"$.distortion: expected a list of numbers, got {dist!r}")
    out["distortion"] = tuple(_number(v, f"$.distortion[{k}]") for k, v in enumerate(dist))
    return out


def write(layout) -> dict:
    """The top-level keys of ``layout`` that differ from their defaults."""
    out: dict[str, Any] = {}
    if layout.science_fibers is not None:
        out["science_fibers"] = list(layout.science_fibers)
    if layout.plate_scale is not None:
        out["plate_scale"] = layout.plate_scale
    if layout.distortion:
        out["distortion"] = list(layout.distortion)
    return out
