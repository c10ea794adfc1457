"""Files written atomically: a temporary file beside the target, renamed over it.

A reader, or a rerun after a kill, sees either the old file or the whole new one,
never half of one. Every writer of the package that replaces a file goes through
:func:`atomic_path`.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


def _umask() -> int:
    """The process umask, read without changing it where the system allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)  # elsewhere: read it by setting it (briefly)
    os.umask(old)
    return old


def _create_beside(path: Path) -> tuple[int, Path]:
    """Create a new, empty temporary file beside ``path``; its descriptor and path.

    ``tempfile.mkstemp`` opens with ``O_CREAT | O_EXCL | O_NOFOLLOW``: the name is
    new, never an existing file nor a symbolic link someone placed there, so the
    write can clobber nothing. It is made with the permissions an ordinary
    ``open`` would give (``0o666`` less the umask), not ``mkstemp``'s ``0o600``.
    """
    directory = path.parent if str(path.parent) else Path(".")
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=directory)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
    except OSError:  # a filesystem without modes (some mounts): keep mkstemp's
        pass
    return fd, Path(name)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` that replaces ``path`` when the block succeeds.

    Parameters
    ----------
    path : str or Path
        The final file; its directory must exist.

    Yields
    ------
    Path
        ``.{name}.{pid}.{random}.tmp`` in the directory of ``path``, already created
        (empty) by this process; the block writes the whole content there.

    Notes
    -----
    The temporary file lies in the target's directory so that the rename stays on
    one filesystem, where ``os.replace`` is atomic. Its name holds the pid and a
    random part, and it is created with ``O_EXCL | O_NOFOLLOW``
    (``tempfile.mkstemp``), so concurrent writers of one path never share it and
    no existing file or symbolic link of that name is ever opened; it ends in
    ``.tmp``, so no ``*.json`` or ``*.h5`` pattern takes it for a finished file.

    The rename replaces the directory entry ``path`` itself: when ``path`` is a
    symbolic link, the link is replaced by the new file and the file it pointed
    to is left untouched (the command line refuses such an output path unless
    ``--force``: :func:`astrobot_mnf.cli.outputs.check_output`).

    When the block or the rename raises, the temporary file is removed, the
    exception propagates and ``path`` is left as it was. The removal itself never
    raises: on a read-only filesystem even ``unlink`` fails, and the caller should
    see the first error, not that one.

    Examples
    --------
    >>> with atomic_path("out.h5") as tmp:  # doctest: +SKIP
    ...     with h5py.File(tmp, "w") as f:
    ...         f["x"] = data
    """
    path = Path(path)
    fd, tmp = _create_beside(path)
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a new temporary file, ``fsync`` and a rename.

    The bytes go through the descriptor that created the temporary file (see
    :func:`atomic_path`), so nothing is ever opened by name twice. The ``fsync``
    before the rename makes a full disk (or a quota) fail here, on the temporary
    file, rather than leave a renamed file whose end was never stored.

    Raises
    ------
    OSError
        The write, the sync or the rename failed (``ENOSPC`` on a full disk);
        ``path`` is unchanged and no temporary file is left behind.
    """
    path = Path(path)
    fd, tmp = _create_beside(path)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` as UTF-8 to ``path`` atomically (:func:`write_bytes_atomic`).

    Raises
    ------
    OSError
        The write or the rename failed; ``path`` is unchanged and no temporary
        file is left behind.
    """
    write_bytes_atomic(path, text.encode("utf-8"))


def save_figure_atomic(fig, path: str | Path, **savefig) -> None:
    """Render a matplotlib figure in memory, then write it with :func:`write_bytes_atomic`.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Anything with matplotlib's ``savefig(file, format=..., **kw)``.
    path : str or Path
        The image file; its suffix names the format (``.png``, ``.svg``, ``.pdf``)
        unless ``format`` is given.
    **savefig
        Passed to ``fig.savefig`` (``dpi``, ``format``, ...).

    Notes
    -----
    Rendering first means a figure that cannot be drawn leaves no file, and a full
    disk leaves the old file (if any) in place: every figure the package writes is
    whole or absent.
    """
    path = Path(path)
    savefig.setdefault("format", path.suffix.lstrip(".").lower() or "png")
    buf = io.BytesIO()
    fig.savefig(buf, **savefig)
    write_bytes_atomic(path, buf.getvalue())
