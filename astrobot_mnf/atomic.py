"""Files written atomically: a temporary file beside the target, renamed over it.

A reader, or a rerun after a kill, sees either the old file or the whole new one,
never half of one. Every writer of the package that replaces a file goes through
:func:`atomic_path`.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path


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
        ``.{name}.{pid}.{random}.tmp`` in the directory of ``path``, not yet created;
        the block writes the whole content there.

    Notes
    -----
    The temporary file lies in the target's directory so that the rename stays on
    one filesystem, where ``os.replace`` is atomic. Its name holds the pid and a
    random part, so concurrent writers of one path never share it, and ends in
    ``.tmp``, so no ``*.json`` or ``*.h5`` pattern takes it for a finished file.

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
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` as UTF-8 to ``path`` through :func:`atomic_path`.

    Raises
    ------
    OSError
        The write or the rename failed; ``path`` is unchanged and no temporary
        file is left behind.
    """
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
