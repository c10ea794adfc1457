"""Checks shared by every configuration object and input reader.

Each raises an :class:`~astrobot_mnf.errors.InputError` (or the given subclass)
whose message names the field and the bad value.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from astrobot_mnf.errors import InputError


def positive(name: str, value, strict: bool = True) -> None:
    """``value`` is a finite real number ``> 0`` (``>= 0`` when not ``strict``)."""
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (value <= 0 if strict else value < 0):
        raise InputError(
            f"{name}: must be a finite number {'>' if strict else '>='} 0, got {value!r}"
        )


def integer(name: str, value, minimum: int) -> None:
    """``value`` is an integer ``>= minimum`` (booleans are not integers)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise InputError(f"{name}: must be an integer >= {minimum}, got {value!r}")


def read_text(path: str | Path, error: type[InputError] = InputError) -> str:
    """The text of an input file, or ``error`` naming the file and what is wrong.

    Missing files, directories, unreadable or non-UTF-8 files and empty files are
    all reported as one-line errors.
    """
    path = Path(path)
    src = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error("no such file", src) from None
    except IsADirectoryError:
        raise error("is a directory, not a file", src) from None
    except UnicodeDecodeError:
        raise error("not a UTF-8 text file (binary file?)", src) from None
    except OSError as exc:
        raise error(f"cannot read: {exc.strerror or exc}", src) from None
    if not text.strip():
        raise error("empty file", src)
    return text


def _reject_constant(name: str):
    raise ValueError(f"non-finite number {name} is not allowed")


def parse_json(text: str, source: str, error: type[InputError] = InputError):
    """Parse JSON text strictly: ``NaN`` and ``Infinity`` literals are rejected.

    Raises ``error`` naming ``source`` and, for syntax errors, the line and column.
    """
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise error(
            f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})", source
        ) from None
    except ValueError as exc:  # NaN / Infinity literals
        raise error(str(exc), source) from None


def target_list_document(doc, fmt: str, version: int, keys: set, units: dict, error):
    """Check the envelope of a JSON document holding a ``targets`` list; return the
    document (a bare list becomes one) and its ``targets`` entries.

    Shared by the targets files and the assignment catalogs: ``format``, ``version``,
    no unknown top-level ``keys``, the only supported ``units``; ``error`` is the
    :class:`InputError` kind to raise, with messages naming the JSON path.
    """
    if isinstance(doc, list):  # a bare list of entries is accepted too
        doc = {"format": fmt, "version": version, "targets": doc}
    if not isinstance(doc, dict):
        raise error(f"$: expected a JSON object, got {type(doc).__name__}")
    extra = sorted(set(doc) - keys)
    if extra:
        raise error(f"$.{extra[0]}: unknown key")
    if doc.get("format") != fmt:
        raise error(f"$.format: expected {fmt!r}, got {doc.get('format')!r}")
    if doc.get("version") != version:
        raise error(f"$.version: unsupported version {doc.get('version')!r}")
    got = doc.get("units", units)
    if got != units:
        names = " and ".join(units.values())
        verb = "is" if len(units) == 1 else "are"
        raise error(f"$.units: only {names} {verb} supported, got {got!r}")
    raw = doc.get("targets")
    if not isinstance(raw, list):
        raise error(f"$.targets: expected a list, got {type(raw).__name__}")
    return doc, raw
