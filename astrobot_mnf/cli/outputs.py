"""Output paths, checked before the expensive work starts, and written atomically.

A planning run can take minutes; a bad ``--plot`` suffix, a missing directory or a
read-only filesystem found only at the end (after ``--out`` was already written)
wastes that time and ends in a traceback. Every command therefore calls
:func:`check_output` for each of its output paths right after parsing, and calls
its writers (atomic ones: :mod:`astrobot_mnf.atomic`) through :func:`guarded_write`,
which turns what they raise into one line.

Rules of :func:`check_output`:

- the suffix is one the writer supports;
- the directory exists, is a directory and accepts a new file (tried, not guessed
  from permission bits: root ignores them, a read-only mount does not);
- the path is not one of the command's input files — never, ``--force`` or not;
- an existing file is replaced only when it is of the kind the command writes
  (an HDF5 file for ``--out``), or with ``--force``;
- a symbolic link is refused unless ``--force`` (never followed: with ``--force``
  the link itself is removed here, before the work, and the writer creates a new
  file; the file it pointed to is not touched). ``batch --out`` passes no ``force`` (its file is
  appended to in place, and its lock is named after the path), so there a link is
  always refused.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

from astrobot_mnf.errors import InputError

HDF5_SUFFIXES = (".h5", ".hdf5")
PLOT_SUFFIXES = (".png", ".pdf", ".svg")
ANIMATION_SUFFIXES = (".gif", ".html", ".mp4")
JSON_SUFFIXES = (".json",)
TARGET_SUFFIXES = (".json", ".csv")
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


def add_force_option(parser) -> None:
    """Add ``--force`` (replace existing outputs; plan a targets file made for another layout)."""
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace an existing output file of another kind, and plan a targets file "
        "made for another layout",
    )


def is_hdf5(path) -> bool:
    """Whether ``path`` starts with the HDF5 signature (at offset 0)."""
    try:
        with open(path, "rb") as f:
            return f.read(8) == _HDF5_MAGIC
    except OSError:
        return False


def is_result_file(path) -> bool:
    """Whether ``path`` is a result file of ``run --out`` (not a batch file, nor any HDF5)."""
    if not is_hdf5(path):
        return False
    import h5py

    from astrobot_mnf.store.result_file import FORMAT

    try:
        with h5py.File(path, "r") as f:
            return f.attrs.get("format") == FORMAT
    except OSError:
        return False


def is_targets_file(path) -> bool:
    """Whether ``path`` reads as a targets file (JSON or CSV) of this toolkit."""
    from astrobot_mnf.targets import load_targets

    try:
        load_targets(path)
    except InputError:
        return False
    return True


def is_animation(path) -> bool:
    """Whether ``path`` is a GIF or HTML animation this toolkit wrote (its mark is in it)."""
    from astrobot_mnf.viz.animate import ANIMATION_MARK

    try:
        with open(path, "rb") as f:
            head = f.read(1 << 20)  # the GIF comment and the HTML head come first
    except OSError:
        return False
    return ANIMATION_MARK in head


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def _probe_directory(directory: Path, option: str, path: str) -> None:
    if not directory.exists():
        raise InputError(f"{option}: cannot write: no directory {str(directory)!r}", path)
    if not directory.is_dir():
        raise InputError(f"{option}: cannot write: {str(directory)!r} is not a directory", path)
    try:
        fd, probe = tempfile.mkstemp(prefix=".astrobot-probe-", dir=directory)
    except OSError as exc:
        raise InputError(
            f"{option}: cannot write in {str(directory)!r} ({exc.strerror or exc})", path
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def check_output(
    path,
    option: str,
    suffixes: Iterable[str],
    inputs: Iterable = (),
    force: bool = False,
    replaceable: Callable[[Path], bool] | None = None,
) -> Path:
    """Check an output file path before any work (see the module rules).

    Parameters
    ----------
    path : str or Path
        The output file.
    option : str
        The option that named it (``--out``), for the message.
    suffixes : iterable of str
        Allowed suffixes, lower case with the dot.
    inputs : iterable of str or Path
        The command's input files; the output may be none of them.
    force : bool
        Replace an existing file even when ``replaceable`` says no.
    replaceable : callable, optional
        ``replaceable(path)`` is true when an existing file may be replaced without
        ``--force`` (default: any existing regular file may).

    Returns
    -------
    Path

    Raises
    ------
    InputError
        One line naming the path and the problem.
    """
    p = Path(path)
    src = str(path)
    allowed = tuple(suffixes)
    for other in inputs:
        if other is not None and _same_file(p, Path(other)):
            raise InputError(f"{option}: is an input of this command; never overwritten", src)
    if p.suffix.lower() not in allowed:
        raise InputError(
            f"{option}: unsupported file type {p.suffix or '(none)'!r} (use {', '.join(allowed)})",
            src,
        )
    if p.is_dir():
        raise InputError(f"{option}: is a directory", src)
    if p.is_symlink():
        if not force:
            raise InputError(
                f"{option}: is a symbolic link (to {os.readlink(p)!r}); outputs are never "
                "written through a link: name the real file, or use --force (where the "
                "command has it) to replace the link itself",
                src,
            )
    elif p.exists() and not force and replaceable is not None and not replaceable(p):
        raise InputError(
            f"{option}: exists and is not a file this command writes; use --force to replace it",
            src,
        )
    _probe_directory(p.parent if str(p.parent) else Path("."), option, src)
    if p.is_symlink():
        # --force: the link goes now (never its target), so that every writer, atomic
        # or not (a figure, an animation), creates a new file of its own
        try:
            os.unlink(p)
        except OSError as exc:
            why = exc.strerror or exc
            raise InputError(f"{option}: cannot remove the link ({why})", src) from None
    return p


def check_output_dir(path, option: str, inputs: Iterable = ()) -> Path:
    """Check an output directory: absent (its parent must be writable) or a writable directory.

    Raises
    ------
    InputError
        The path exists and is not a directory, is an input, or cannot be written.
    """
    p = Path(path)
    src = str(path)
    for other in inputs:
        if other is not None and _same_file(p, Path(other)):
            raise InputError(f"{option}: is an input of this command", src)
    if p.exists():
        if not p.is_dir():
            raise InputError(f"{option}: exists and is not a directory", src)
        _probe_directory(p, option, src)
    else:
        parent = p.parent if str(p.parent) else Path(".")
        # missing intermediate directories are created, like mkdir -p: find the first
        # existing ancestor and check that one
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        _probe_directory(parent, option, src)
    return p


def guarded_write(path, write: Callable[[], None]) -> None:
    """Call a writer that does its own file handling, turning ``OSError`` into one line.

    For the package's writers (the layout, the result file, the figures): whatever
    they raise as ``OSError`` (or as ``ValueError`` from an unsupported format)
    becomes an :class:`InputError`.
    """
    try:
        write()
    except InputError:
        raise
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", str(path)) from None
    except ValueError as exc:
        raise InputError(f"cannot write: {exc}", str(path)) from None
