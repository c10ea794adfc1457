"""Locate the bundled layout files (``layouts/*.json``).

In an installed wheel the files live in ``astrobot_mnf/layouts``; in a source
checkout (editable install) they live in the repository's ``layouts/``.
"""

from __future__ import annotations

from pathlib import Path

from astrobot_mnf.errors import InputError

DEFAULT_LAYOUT = "sdss-v-like"


def layouts_dir() -> Path:
    """The directory holding the bundled layout JSON files."""
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "layouts", here.parent / "layouts"):
        if candidate.is_dir():
            return candidate
    raise InputError("bundled layouts not found (is the package installed correctly?)")


def bundled_layouts() -> list[str]:
    """Names of the bundled layouts."""
    return sorted(p.stem for p in layouts_dir().glob("*.json"))


def bundled_layout_path(name: str = DEFAULT_LAYOUT) -> Path:
    """Path of a bundled layout by name (``demo-19``, ``sdss-v-like``, ...)."""
    path = layouts_dir() / f"{name}.json"
    if not path.is_file():
        have = ", ".join(bundled_layouts())
        raise InputError(f"layout: no bundled layout {name!r} (have: {have})")
    return path


def resolve_layout_path(spec: str | None) -> Path:
    """A layout argument as a path: a file, or the name of a bundled layout.

    ``None`` gives the bundled default layout. A name without ``.json`` and without
    a ``/`` that is not an existing file is looked up among the bundled layouts.
    """
    if spec is None:
        return bundled_layout_path(DEFAULT_LAYOUT)
    path = Path(spec)
    if path.suffix.lower() != ".json" and not path.exists() and "/" not in spec:
        return bundled_layout_path(spec)
    return path
