"""Worker processes that never outlive the batch process that started them.

Pool workers are children of multiprocessing's forkserver, not of the batch
process, so neither ``os.getppid()`` nor ``PR_SET_PDEATHSIG`` tells them that the
batch process died. Each worker therefore runs a watchdog thread that polls the
batch process's pid and ends the worker when it is gone — SIGKILL included, which
no handler sees. With the workers gone, the forkserver and the resource tracker
see their pipes close and exit too: nothing is left running.
"""

from __future__ import annotations

import os
import sys
import threading

#: How often the watchdog looks (s); a worker exits at most this long after its parent.
POLL_S = 0.5


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` runs (an unreaped zombie counts as dead)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    if sys.platform.startswith("linux"):
        try:
            with open(f"/proc/{pid}/stat", "rb") as f:
                # the state follows the parenthesised command name, which may hold spaces
                state = f.read().rsplit(b")", 1)[1].split()[0]
        except (OSError, IndexError):
            return False
        return state not in (b"Z", b"X")
    return True


def _watch(pid: int, poll_s: float) -> None:
    stop = threading.Event()
    while not stop.wait(poll_s):
        if not process_alive(pid):
            # no cleanup to do: the field in flight is lost and redone on resume
            os._exit(1)


def exit_with_parent(pid: int, poll_s: float = POLL_S) -> threading.Thread:
    """Start a daemon thread that ends this process when process ``pid`` is gone.

    Parameters
    ----------
    pid : int
        The process to outlive not.
    poll_s : float
        Seconds between two checks.

    Returns
    -------
    threading.Thread
        The watchdog (a daemon; it never returns while ``pid`` lives).
    """
    t = threading.Thread(target=_watch, args=(int(pid), poll_s), name="exit-with-parent")
    t.daemon = True
    t.start()
    return t
