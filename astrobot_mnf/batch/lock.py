"""An advisory lock file beside a batch file, so that two runs never write one file.

HDF5's own file locking is often switched off (``HDF5_USE_FILE_LOCKING=FALSE``, the
usual setting on network filesystems), and then two batches on one ``--out`` both
"succeed" and corrupt it. ``BatchLock`` takes an exclusive ``flock`` on
``<out>.lock`` (per open file, so it also stops a second run inside the same
process; Linux maps it onto NFS byte-range locks); the kernel drops it when the
holder dies, even by ``kill -9``, so a stale lock file never blocks a resume.
Where ``fcntl`` does not exist (Windows) the lock is a no-op.
"""

from __future__ import annotations

import contextlib
import os
import stat

from astrobot_mnf.errors import InputError

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None


def lock_path(out) -> str:
    """The lock file of batch file ``out``: ``<out>.lock`` beside it."""
    return os.fspath(out) + ".lock"


class BatchLock:
    """Hold ``<out>.lock`` exclusively for the life of the ``with`` block.

    Parameters
    ----------
    out : str or Path
        The batch file to protect.

    Raises
    ------
    InputError
        Another process holds the lock (its pid is named when known), or the lock
        file cannot be created.
    """

    def __init__(self, out):
        self.out = os.fspath(out)
        self.path = lock_path(out)
        self.fd: int | None = None

    def __enter__(self):
        if fcntl is None:  # pragma: no cover
            return self
        for _ in range(10):  # retried only while another holder removes the file
            try:
                # never through a link planted at the lock's name (it would truncate
                # the link's target): O_NOFOLLOW refuses it, and a regular file only
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
                if not stat.S_ISREG(os.fstat(fd).st_mode):
                    os.close(fd)
                    raise OSError(0, "not a regular file")
            except OSError as exc:
                raise InputError(
                    f"cannot create the lock file {self.path} ({exc.strerror})", self.out
                ) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                holder = _read_pid(fd)
                os.close(fd)
                who = f" (pid {holder})" if holder else ""
                raise InputError(
                    f"in use by another batch{who}: {self.path} is locked; wait for it "
                    "to finish or choose another --out",
                    self.out,
                ) from None
            # The previous holder may have removed the file between our open and
            # our lock: then we locked an orphan inode and must start over.
            try:
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self.fd = fd
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                return self
            os.close(fd)
        raise InputError(f"cannot take the lock {self.path} (it keeps changing)", self.out)

    def __exit__(self, *exc):
        self.release()

    def release(self) -> None:
        """Remove the lock file and drop the lock (removal first: see ``__enter__``)."""
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        with contextlib.suppress(OSError):
            os.close(self.fd)
        self.fd = None


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode().strip()
        return int(text) if text else None
    except (OSError, ValueError, UnicodeDecodeError):
        return None
