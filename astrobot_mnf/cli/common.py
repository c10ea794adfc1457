"""Helpers shared by the subcommands: reading layouts, printing results."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from astrobot_mnf.layout import DEFAULT_LAYOUT, Layout, bundled_layout_path, load_layout


def resolve_layout_path(spec: str | None) -> Path:
    """A layout argument as a path: a file, or the name of a bundled layout.

    ``None`` gives the bundled default layout.
    """
    if spec is None:
        return bundled_layout_path(DEFAULT_LAYOUT)
    path = Path(spec)
    if path.suffix.lower() != ".json" and not path.exists() and "/" not in spec:
        return bundled_layout_path(spec)
    return path


def read_layout(spec: str | None) -> Layout:
    """Load a layout given as a path or a bundled name (see :func:`resolve_layout_path`)."""
    return load_layout(resolve_layout_path(spec))


def print_json(obj) -> None:
    """Write one JSON object on stdout."""
    json.dump(obj, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")
