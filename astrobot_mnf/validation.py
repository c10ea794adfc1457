"""Checks shared by every configuration object and input reader.

Each raises an :class:`~astrobot_mnf.errors.InputError` (or the given subclass)
whose message names the field and the bad value.
"""

from __future__ import annotations

import gc
import json
import math
import os
import stat
import sys
from pathlib import Path

from astrobot_mnf.errors import InputError


def positive(name: str, value, strict: bool = True) -> None:
    """``value`` is a finite real number ``> 0`` (``>= 0`` when not ``strict``)."""
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (value <= 0 if strict else value < 0):
        raise InputError(
            f"{name}: must be a finite number {'>' if strict else '>='} 0, got {value!r}"
        )


def numbers_above(name: str, values, bound: float) -> tuple[float, ...]:
    """``values``: at least one, each a finite real number ``> bound``; as floats."""
    out = []
    for v in values:
        ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        if not ok or v <= bound:
            raise InputError(f"{name}: every value must be a finite number > {bound:g}, got {v!r}")
        out.append(float(v))
    if not out:
        raise InputError(f"{name}: give at least one value")
    return tuple(out)


def integer(name: str, value, minimum: int) -> None:
    """``value`` is an integer ``>= minimum`` (booleans are not integers)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise InputError(f"{name}: must be an integer >= {minimum}, got {value!r}")


#: The largest input file any reader accepts (bytes): layouts, targets files,
#: catalogs and CSV tables. A 108 000-robot hex layout is 9 MB (about 25 MB with
#: every robot's geometry written out) and a 1 000 000-row catalog about 95 MB
#: (JSON) or 47 MB (CSV); 256 MiB leaves room for wider files while keeping the
#: parse of one within a few GB of memory.
MAX_INPUT_BYTES = 256 * 2**20
_CHUNK = 2**20


def _size(n: int) -> str:
    return f"{n / 2**20:.0f} MiB" if n >= 2**20 else f"{n} bytes"


def read_bytes(
    path: str | Path, error: type[InputError] = InputError, limit: int = MAX_INPUT_BYTES
) -> bytes:
    """The bytes of an input file, read in chunks and never more than ``limit`` of them.

    Parameters
    ----------
    path : str or Path
        The file.
    error : type of InputError
        The exception to raise.
    limit : int
        The largest accepted size in bytes (default :data:`MAX_INPUT_BYTES`).

    Returns
    -------
    bytes

    Raises
    ------
    InputError
        Of type ``error``, naming the file: missing, a directory, not a regular file
        (a device such as ``/dev/zero``, a pipe or a socket: refused before a byte is
        read, and opened without blocking so that a pipe with no writer cannot hang),
        unreadable, or larger than ``limit`` (by its size, or while reading a file
        that grows or reports no size).
    """
    src = str(path)
    too_big = f"larger than the {_size(limit)} limit of an input file"
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error("no such file", src) from None
    except IsADirectoryError:
        raise error("is a directory, not a file", src) from None
    except OSError as exc:
        raise error(f"cannot read: {exc.strerror or exc}", src) from None
    with os.fdopen(fd, "rb", buffering=0) as f:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise error("is a directory, not a file", src)
        if not stat.S_ISREG(st.st_mode):
            raise error("not a regular file (a device, pipe or socket)", src)
        if st.st_size > limit:
            raise error(f"{_size(st.st_size)}, {too_big}", src)
        chunks, total = [], 0
        try:
            while chunk := f.read(min(_CHUNK, limit + 1 - total)):
                chunks.append(chunk)
                total += len(chunk)
                if total > limit:
                    raise error(too_big, src)
        except OSError as exc:
            raise error(f"cannot read: {exc.strerror or exc}", src) from None
    return b"".join(chunks)


def read_text(path: str | Path, error: type[InputError] = InputError) -> str:
    """The text of an input file, or ``error`` naming the file and what is wrong.

    Missing files, directories, devices, pipes, files over :data:`MAX_INPUT_BYTES`,
    unreadable or non-UTF-8 files and empty files are all reported as one-line
    errors (:func:`read_bytes`). Line ends are read as Python's text mode reads
    them (``\\r\\n`` and ``\\r`` become ``\\n``).
    """
    src = str(path)
    try:
        text = read_bytes(path, error).decode("utf-8")
    except UnicodeDecodeError:
        raise error("not a UTF-8 text file (binary file?)", src) from None
    text = text.replace("\r\n", "\n").replace("\r", "\n")
    if not text.strip():
        raise error("empty file", src)
    return text


def _reject_constant(name: str):
    raise ValueError(f"non-finite number {name} is not allowed")


def parse_json(text: str, source: str, error: type[InputError] = InputError):
    """Parse JSON text strictly: ``NaN`` and ``Infinity`` literals are rejected.

    Raises ``error`` naming ``source`` and, for syntax errors, the line and column;
    also for a document nested too deeply for the parser (``RecursionError``).
    The cyclic garbage collector is off while the parser runs: a collection at the
    parser's deepest recursion would run other objects' finalizers with no stack left
    (their errors then reached stderr beside the one-line message).
    """
    collecting = gc.isenabled()
    gc.disable()
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise error(
            f"not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})", source
        ) from None
    except ValueError as exc:  # NaN / Infinity literals, integers of > 4300 digits
        raise error(str(exc), source) from None
    except RecursionError:
        raise error(
            f"not usable JSON: nested deeper than {sys.getrecursionlimit()} levels", source
        ) from None
    finally:
        if collecting:
            gc.enable()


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
