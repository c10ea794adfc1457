"""The one local process pool: forkserver workers that never outlive the caller.

Batch fields (:func:`astrobot_mnf.batch.engines.run_pool`) and the paper's seeds
(:func:`astrobot_mnf.paper.engine.run_seeds`) run on it. Its workers:

- are started by the ``forkserver`` method, not ``fork``: a forked worker would
  inherit the caller's open files (a batch file, and with it its lock, which would
  then outlive a killed caller until the worker exits);
- die with the caller, ``kill -9`` included (:mod:`astrobot_mnf.orphans`: the
  kernel's parent-death signal, and a watchdog thread polling the caller's pid);
- ignore SIGINT, which reaches the whole process group: the caller alone decides
  what stops, and when it stops early (Ctrl-C, an error, the consumer closing the
  iterator) it terminates the workers instead of waiting for their current tasks.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from astrobot_mnf import orphans


def _init(parent_pid: int, initializer: Callable | None, initargs: tuple) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # SIGTERM from the caller's cleanup ends a worker at once, mid-task.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # die with the forkserver (our parent), which dies with the caller
    if orphans.set_parent_death_signal() and os.getppid() == 1:
        os._exit(1)
    # workers are children of the forkserver, not of the caller: they watch its pid
    # and exit when it is gone, which in turn lets the forkserver and the resource
    # tracker exit
    orphans.exit_with_parent(parent_pid)
    if initializer is not None:
        initializer(*initargs)


def _executor(workers: int, initializer, initargs) -> ProcessPoolExecutor:
    ctx = multiprocessing.get_context("forkserver")
    # a forkserver started from here dies with this process (see astrobot_mnf.orphans;
    # a light module, imported first, so that this holds from the forkserver's start)
    os.environ[orphans.ENV_BATCH_PID] = str(os.getpid())
    ctx.set_forkserver_preload(["astrobot_mnf.orphans", "__main__"])
    return ProcessPoolExecutor(
        max_workers=workers,
        initializer=_init,
        initargs=(os.getpid(), initializer, initargs),
        mp_context=ctx,
    )


def _terminate(ex: ProcessPoolExecutor) -> None:
    # workers ignore SIGINT, so stop them instead of waiting for their current tasks
    # (which a resumable caller redoes anyway); no public handle on them exists
    procs = list((getattr(ex, "_processes", None) or {}).values())
    for proc in procs:
        proc.terminate()
    ex.shutdown(wait=False, cancel_futures=True)
    for proc in procs:  # reap them, so that none outlives the call
        proc.join(timeout=5)


def imap_unordered(
    fn: Callable,
    tasks: Iterable[tuple],
    workers: int,
    initializer: Callable | None = None,
    initargs: tuple = (),
) -> Iterator:
    """Run ``fn(*args)`` for every ``args`` of ``tasks`` on a pool; yield results as they come.

    At most ``2 * workers`` tasks are in flight, so results (a field's paths are
    large) never pile up in memory. A worker's exception is raised here; it, an
    interrupt or closing the iterator early terminates the workers.

    Parameters
    ----------
    fn : callable
        A module-level (picklable) function.
    tasks : iterable of tuple
        The arguments of each call.
    workers : int
        Worker processes.
    initializer : callable, optional
        Called in each worker with ``initargs`` once it has started (after the
        signal and orphan set-up), e.g. to keep data that every task shares.
    initargs : tuple
        Its arguments (pickled once per worker).

    Yields
    ------
    object
        ``fn``'s return values, in completion order.
    """
    tasks = list(tasks)
    ex = _executor(workers, initializer, initargs)
    pending, nxt, clean = set(), 0, False
    try:
        while nxt < len(tasks) or pending:
            while nxt < len(tasks) and len(pending) < 2 * workers:
                pending.add(ex.submit(fn, *tasks[nxt]))
                nxt += 1
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield fut.result()
        ex.shutdown(wait=True)
        clean = True
    finally:
        if not clean:
            _terminate(ex)
