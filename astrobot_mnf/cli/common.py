"""Helpers shared by the subcommands: reading layouts, printing results."""

from __future__ import annotations

import json
import math
import sys

from astrobot_mnf.layout import Layout, load_layout
from astrobot_mnf.layout.presets import resolve_layout_path


def read_layout(spec: str | None) -> Layout:
    """Load a layout given as a path or a bundled name (see :func:`resolve_layout_path`)."""
    return load_layout(resolve_layout_path(spec))


def count(n: int, noun: str) -> str:
    """``"1 robot"``, ``"2 robots"``: a count and its noun in the right number."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def finite_json(obj):
    """``obj`` with every infinite or NaN float replaced by None (JSON has neither)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_json(v) for v in obj]
    return obj


def number_or_na(value, spec: str) -> str:
    """``value`` formatted with ``spec``, or ``n/a`` for None, an infinite value or NaN."""
    if value is None or not math.isfinite(value):
        return "n/a"
    return format(value, spec)


def print_json(obj) -> None:
    """Write one JSON object on stdout."""
    json.dump(obj, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")
