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
  iterator) it terminates the workers instead of waiting for their current tasks;
- never run the caller's main module. multiprocessing prepares a forkserver (or
  spawn) child by running the caller's ``__main__`` again in it, as ``__mp_main__``,
  so that functions defined there can be unpickled; for a script without an
  ``if __name__ == "__main__":`` guard that runs the whole script, a batch on the
  same file included, in every worker (and ``python - < script`` names a file,
  ``<stdin>``, that does not exist). The pool runs package functions only, so its
  workers are started without the main module (:class:`_Worker`), and
  :func:`imap_unordered` refuses a function defined in ``__main__``.
"""

from __future__ import annotations

import functools
import io
import multiprocessing
import os
import signal
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import process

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


#: The preparation data that makes a new process run the caller's main module.
_MAIN_KEYS = ("init_main_from_name", "init_main_from_path")


class _Worker(process.BaseProcess):
    """A pool worker: a forkserver child that does not run the caller's main module."""

    _start_method = "forkserver"

    @staticmethod
    def _Popen(process_obj):
        return _launcher()(process_obj)


@functools.cache
def _launcher() -> type:
    """The forkserver ``Popen`` of :class:`_Worker` (built on first use: POSIX only)."""
    from multiprocessing import context, forkserver, popen_forkserver, spawn, util

    class Launch(popen_forkserver.Popen):
        # the standard library's ``_launch`` (as in CPython 3.11 up to its main
        # branch), with the main module left out of the preparation data
        def _launch(self, process_obj):
            prep_data = spawn.get_preparation_data(process_obj._name)
            for key in _MAIN_KEYS:
                prep_data.pop(key, None)
            buf = io.BytesIO()
            context.set_spawning_popen(self)
            try:
                context.reduction.dump(prep_data, buf)
                context.reduction.dump(process_obj, buf)
            finally:
                context.set_spawning_popen(None)
            self.sentinel, w = forkserver.connect_to_new_process(self._fds)
            # the child watches this duplicate of the data pipe to learn of our death
            parent_w = os.dup(w)
            self.finalizer = util.Finalize(self, util.close_fds, (parent_w, self.sentinel))
            with open(w, "wb", closefd=True) as f:
                f.write(buf.getbuffer())
            self.pid = forkserver.read_signed(self.sentinel)

    return Launch


@functools.cache
def _context() -> multiprocessing.context.BaseContext:
    """The forkserver context whose processes are :class:`_Worker` objects."""
    base = type(multiprocessing.get_context("forkserver"))
    return type("WorkerContext", (base,), {"Process": _Worker})()


def _check_importable(objs: Iterable) -> None:
    """Refuse a function or class of ``__main__``: the workers do not import it."""
    for obj in objs:
        if callable(obj) and getattr(obj, "__module__", None) == "__main__":
            name = getattr(obj, "__qualname__", repr(obj))
            raise ValueError(
                f"{name} is defined in __main__, which pool workers do not import; "
                "define it in an importable module"
            )


def _executor(workers: int, initializer, initargs) -> ProcessPoolExecutor:
    ctx = _context()
    # a forkserver started from here dies with this process (see astrobot_mnf.orphans;
    # a light module, imported first, so that this holds from the forkserver's start);
    # not "__main__" (the default): the forkserver must not run the caller's script
    os.environ[orphans.ENV_BATCH_PID] = str(os.getpid())
    ctx.set_forkserver_preload(["astrobot_mnf.orphans"])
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
        A module-level (picklable) function of an importable module, not of
        ``__main__`` (which the workers do not run).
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

    Raises
    ------
    ValueError
        ``fn``, ``initializer`` or a callable argument is defined in ``__main__``.
    """
    tasks = list(tasks)
    _check_importable([fn, initializer, *initargs, *(arg for task in tasks for arg in task)])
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
