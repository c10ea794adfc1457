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
  :func:`imap_unordered` refuses a function defined in ``__main__``;
- may die (the out-of-memory killer, ``kill -9``) without ending the run: the
  tasks a dead worker's pool lost are run again on a fresh pool, and a task whose
  worker dies :data:`MAX_ATTEMPTS` times is given up (:class:`WorkerLost`, raised
  once every other task is done).
"""

from __future__ import annotations

import functools
import io
import multiprocessing
import os
import signal
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import process

from astrobot_mnf import orphans
from astrobot_mnf.errors import InputError

#: Deaths of its worker process after which a task is given up (not run again).
MAX_ATTEMPTS = 2


class WorkerLost(InputError):
    """Tasks given up because their worker process died :data:`MAX_ATTEMPTS` times.

    A fault, not bad input, but reported the same way (one line, exit code 2, from
    the command line). Raised by :func:`imap_unordered` after every other task has
    finished and been yielded.

    Attributes
    ----------
    tasks : tuple of int
        Positions (in the ``tasks`` given) of the tasks given up; empty when workers
        died :data:`MAX_ATTEMPTS` times in a row with no task to blame (then every
        unfinished task is left undone).
    causes : dict
        Task position (``-1`` for deaths blamed on no task) to the list of its
        workers' deaths, e.g. ``["killed by SIGKILL", "killed by SIGKILL"]``.
    """

    def __init__(self, message: str, tasks: Iterable[int] = (), causes: dict | None = None):
        super().__init__(message)
        self.tasks = tuple(tasks)
        self.causes = dict(causes or {})


#: In a worker: the write end of its pool's "started" pipe (see :class:`_Pool`).
_STARTED: list = []


def _init(parent_pid: int, started, initializer: Callable | None, initargs: tuple) -> None:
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
    _STARTED[:] = [started]
    if initializer is not None:
        initializer(*initargs)


def _call(index: int, fn: Callable, args: tuple):
    """Run task ``index`` in a worker, having told the caller which process runs it.

    One message of a few dozen bytes is a single ``write`` to the pipe, atomic
    between the workers that share it; it is sent before the task starts, so a
    worker killed in the middle of its task has named it.
    """
    _STARTED[0].send((index, os.getpid()))
    return fn(*args)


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


def _executor(workers: int, initializer, initargs, started) -> ProcessPoolExecutor:
    ctx = _context()
    # a forkserver started from here dies with this process (see astrobot_mnf.orphans;
    # a light module, imported first, so that this holds from the forkserver's start);
    # not "__main__" (the default): the forkserver must not run the caller's script
    os.environ[orphans.ENV_BATCH_PID] = str(os.getpid())
    ctx.set_forkserver_preload(["astrobot_mnf.orphans"])
    return ProcessPoolExecutor(
        max_workers=workers,
        initializer=_init,
        initargs=(os.getpid(), started, initializer, initargs),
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


def _describe(exitcode: int) -> str:
    """How a worker process ended, in words (``killed by SIGKILL``, ``exit code 3``)."""
    if exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit code {exitcode}"


def _broken(fut) -> bool:
    """Whether a future of a broken executor is lost (failed or never resolved)."""
    return not fut.done() or isinstance(fut.exception(), BrokenProcessPool)


class _Pool:
    """One executor and the pipe on which its workers name the task they start.

    When a worker dies, :class:`ProcessPoolExecutor` fails every unfinished future
    with :class:`BrokenProcessPool` and terminates (SIGTERM) the other workers;
    the pipe says which task the dead one (ended any other way) was running.
    """

    def __init__(self, workers: int, initializer, initargs):
        self.reader, self.writer = _context().Pipe(duplex=False)
        self.ex = _executor(workers, initializer, initargs, self.writer)
        self.running: dict[int, int] = {}  # worker pid -> the task it started last

    def drain(self) -> None:
        """Read the workers' messages (often, so that the pipe never fills)."""
        while self.reader.poll():
            index, pid = self.reader.recv()
            self.running[pid] = index

    def deaths(self) -> tuple[dict[int, int], dict[int, int]]:
        """After a breakage: ``{pid: exit code}`` of the workers that died by
        themselves (not terminated by the executor), and of all its workers."""
        procs = dict(self.ex._processes or {})  # no public handle on them exists
        # wait for the manager thread to fail the futures and reap the workers
        self.ex.shutdown(wait=True)
        self.drain()
        codes = {pid: p.exitcode for pid, p in procs.items() if p.exitcode is not None}
        dead = {pid: c for pid, c in codes.items() if c != -signal.SIGTERM}
        return dead, codes

    def close(self) -> None:
        self.reader.close()
        self.writer.close()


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

    A worker process that dies (the out-of-memory killer, ``kill -9``) breaks its
    executor, which fails every unfinished task: those are run again on a fresh
    one (tasks must therefore be deterministic and safe to repeat). The task that
    was running on the dead worker is blamed; one blamed :data:`MAX_ATTEMPTS`
    times is not run again, and :class:`WorkerLost` is raised after every other
    task has been yielded.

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
    WorkerLost
        Tasks whose worker died :data:`MAX_ATTEMPTS` times (after the other
        tasks), or workers that died that many times in a row with no task to
        blame (at once).
    """
    tasks = list(tasks)
    _check_importable([fn, initializer, *initargs, *(arg for task in tasks for arg in task)])
    todo = deque(range(len(tasks)))
    deaths: dict[int, list[str]] = {}  # task -> its workers' deaths; -1: blamed on none
    given_up: list[int] = []
    blind = 0  # deaths in a row blamed on no task, with no task finished since
    pending: dict = {}  # future -> task
    cur = _Pool(workers, initializer, initargs)
    clean = False
    try:
        while todo or pending:
            broken = False
            while todo and len(pending) < 2 * workers:
                try:
                    fut = cur.ex.submit(_call, todo[0], fn, tasks[todo[0]])
                except BrokenProcessPool:
                    broken = True
                    break
                pending[fut] = todo.popleft()
            if not broken:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                cur.drain()
                broken = any(_broken(f) for f in done)
                if not broken:
                    for fut in done:
                        del pending[fut]
                        blind = 0
                        yield fut.result()  # a task's own exception is raised here
                    continue
            # a worker died: the executor fails every unfinished future
            dead, codes = cur.deaths()
            ok = [f for f in pending if not _broken(f)]
            results = sorted(((pending[f], f) for f in ok), key=lambda r: r[0])
            lost = sorted(pending[f] for f in pending if _broken(f))
            pending.clear()
            blamed = {cur.running.get(pid): code for pid, code in dead.items()}
            blamed = {i: code for i, code in blamed.items() if i in lost}
            for i, code in blamed.items():
                deaths.setdefault(i, []).append(_describe(code))
            if not blamed:  # killed while idle or starting, or by SIGTERM from outside
                how = sorted({_describe(c) for c in (dead or codes).values()})
                deaths.setdefault(-1, []).append(" or ".join(how) or "ended")
            blind = 0 if blamed or ok else blind + 1
            retry = [i for i in lost if len(deaths.get(i, ())) < MAX_ATTEMPTS]
            given_up += [i for i in lost if i not in retry]
            todo.extendleft(reversed(retry))
            cur.close()
            cur = _Pool(workers, initializer, initargs)
            for _, fut in results:
                yield fut.result()
            if blind >= MAX_ATTEMPTS:
                raise WorkerLost(
                    f"worker processes died {blind} times in a row with no task to blame "
                    f"({', '.join(deaths[-1][-blind:])}); "
                    f"{len(todo) + len(given_up)} of {len(tasks)} tasks not done",
                    (),
                    deaths,
                )
        cur.ex.shutdown(wait=True)
        clean = True
    finally:
        if not clean:
            _terminate(cur.ex)
        cur.close()
    if given_up:
        given_up.sort()
        first = given_up[0]
        raise WorkerLost(
            f"{len(given_up)} of {len(tasks)} tasks given up: their worker process died "
            f"{MAX_ATTEMPTS} times (task {first}: {', '.join(deaths[first])})",
            given_up,
            {i: deaths[i] for i in given_up},
        )
