"""Worker processes that never outlive the batch process that started them.

Pool workers are children of multiprocessing's forkserver, not of the batch
process, and a killed batch process (SIGKILL included, which no handler sees) used
to leave the workers, the forkserver and the resource tracker running forever.
Two mechanisms prevent that:

- on Linux, the kernel's parent-death signal (``prctl(PR_SET_PDEATHSIG)``): the
  forkserver imports this module (standard library only, so quickly) at start-up
  (``set_forkserver_preload``) and asks
  for SIGKILL when the batch process dies; each worker asks for SIGKILL when the
  forkserver dies. This works even while a worker holds the GIL for seconds (a
  numba compilation), and takes effect at once;
- everywhere, a watchdog thread in each worker that polls the batch process's pid.

With the workers gone, the resource tracker sees its pipe close and exits too.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading

#: How often the watchdog looks (s); a worker exits at most this long after its parent.
POLL_S = 0.5
#: Set by the batch process to its pid before it starts the forkserver.
ENV_BATCH_PID = "ASTROBOT_MNF_BATCH_PID"
_PR_SET_PDEATHSIG = 1


def set_parent_death_signal(sig: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent dies (Linux).

    Returns
    -------
    bool
        Whether the request was made (``False`` off Linux or without libc).
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _forkserver_preload() -> None:
    """In the forkserver (a direct child of the batch process): die with the batch."""
    want = os.environ.get(ENV_BATCH_PID)
    if want is None or want == str(os.getpid()) or "multiprocessing.forkserver" not in sys.modules:
        return  # the batch process itself, or not a forkserver: no change
    set_parent_death_signal()
    if str(os.getppid()) != want:
        os._exit(1)  # the batch process died while this forkserver was starting
    # Each worker the forkserver forks dies with it, from its first instruction on: a
    # worker still unpickling its task (seconds of imports) has no watchdog yet.
    os.register_at_fork(after_in_child=_worker_after_fork)


def _worker_after_fork() -> None:
    forkserver = os.getppid()
    set_parent_death_signal()
    if os.getppid() != forkserver:  # pragma: no cover - the forkserver died in between
        os._exit(1)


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


_forkserver_preload()
