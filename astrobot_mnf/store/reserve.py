"""Disk space held beside a file that grows in place, so that its next write fits.

The batch file is appended to field by field through HDF5, which cannot survive a
write that fails half-way (a full disk): its metadata is left inconsistent and
closing the file can end the process with a segmentation fault. So the space a
field needs is taken *before* the field is written: a reserve file beside the
batch file is grown with ``posix_fallocate`` to the field's size; when that fails,
the disk is full and nothing was written. When it succeeds, the reserve is
released and the field written into the space just freed.

The promise holds while no other process fills the same disk between the release
and the write (a fraction of a second); see ``docs/reliability.md``.
"""

from __future__ import annotations

import contextlib
import errno
import os
import resource
import tempfile
from pathlib import Path

from astrobot_mnf.errors import InputError

#: Room for HDF5's own metadata (group headers, the summary table's chunks).
OVERHEAD = 1 << 20


class DiskFull(InputError):
    """The disk holding an output has no room for the next write; nothing was written."""


def field_bytes(arrays: dict) -> int:
    """An upper bound of the bytes a field's datasets take in the file.

    Uncompressed sizes (``paths`` are stored as float32), plus :data:`OVERHEAD`;
    gzip only makes them smaller, except for a few bytes per chunk.
    """
    total = OVERHEAD
    for key, arr in arrays.items():
        nbytes = int(getattr(arr, "nbytes", 0)) or 64 * len(arr)
        total += nbytes // 2 if key == "paths" else nbytes
    return total


def _check_size_limit(path: str, nbytes: int) -> None:
    """Refuse a write that would take ``path`` past the process's file-size limit.

    A limit (``ulimit -f``, as batch schedulers set) applies to each file on its
    own, so the reserve file cannot detect it: the batch file's own size is checked.
    """
    soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if soft == resource.RLIM_INFINITY:
        return
    size = os.path.getsize(path) if os.path.exists(path) else 0
    if size + nbytes > soft:
        raise DiskFull(
            f"file-size limit: the next {nbytes / 1e6:.1f} MB would take the file past "
            f"the limit of {soft / 1e6:.1f} MB (ulimit -f); every finished field is kept — "
            "raise the limit and run the same command again to resume",
            path,
        )


class SpaceReserve:
    """A file beside ``path`` that holds disk space for the next write into ``path``.

    Parameters
    ----------
    path : str or Path
        The file whose writes the reserve protects; the reserve is
        ``.{name}.{pid}.{random}.reserve`` in the same directory (the same
        filesystem), created new (never through a link) and removed by :meth:`close`.
    """

    def __init__(self, path):
        path = Path(path)
        directory = path.parent if str(path.parent) else Path(".")
        self._fd, name = tempfile.mkstemp(
            prefix=f".{path.name}.{os.getpid()}.", suffix=".reserve", dir=directory
        )
        self.path = Path(name)
        self.size = 0
        self._target = str(path)

    def probe(self, nbytes: int) -> None:
        """Check that ``nbytes`` can be allocated now, then free them for the write.

        Raises
        ------
        DiskFull
            As :meth:`hold`.
        """
        self.hold(nbytes)
        self.release()

    def hold(self, nbytes: int) -> None:
        """Make sure ``nbytes`` are allocated to the reserve.

        Raises
        ------
        DiskFull
            The filesystem has not that much room (or the process's file-size limit
            is lower); the reserve keeps what it held.
        """
        if nbytes <= self.size:
            return
        _check_size_limit(self._target, nbytes)
        try:
            os.posix_fallocate(self._fd, 0, nbytes)
        except OSError as exc:
            if exc.errno not in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
                raise
            raise DiskFull(
                f"disk full: no room for the next {nbytes / 1e6:.1f} MB ({exc.strerror}); "
                "every finished field is kept — free some space and run the same command "
                "again to resume",
                self._target,
            ) from None
        self.size = nbytes

    def release(self) -> None:
        """Give the reserved space back to the filesystem (for the write that follows)."""
        os.ftruncate(self._fd, 0)
        self.size = 0

    def close(self) -> None:
        """Remove the reserve file; never raises."""
        with contextlib.suppress(OSError):
            os.close(self._fd)
        with contextlib.suppress(OSError):
            self.path.unlink(missing_ok=True)
