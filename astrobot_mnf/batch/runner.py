"""``run_batch``: plan every unfinished field of a batch and store it, resumably."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from astrobot_mnf.batch import engines, preflight
from astrobot_mnf.batch.jobs import BatchSpec
from astrobot_mnf.batch.lock import BatchLock
from astrobot_mnf.batch.progress import progress_bar
from astrobot_mnf.store.batch_file import BatchWriter


@dataclass(frozen=True)
class BatchOutcome:
    """What a call to :func:`run_batch` did.

    Attributes
    ----------
    total : int
        Fields in the batch.
    skipped : int
        Fields found finished in the file (resume) and not rerun.
    planned : int
        Fields planned and written by this call.
    wall_s : float
        Wall time of this call.
    """

    total: int
    skipped: int
    planned: int
    wall_s: float

    @property
    def fields_per_minute(self) -> float:
        """Throughput of this call."""
        return 60.0 * self.planned / self.wall_s if self.wall_s > 0 else float("nan")


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl-C (the CLI exits 143 on it)."""


class _Signals:
    """SIGINT and SIGTERM raise in the main thread, but never in the middle of a write.

    A field being written is finished first (the file stays readable, and the field
    is kept); the interrupt is raised right after. Handlers are installed only in
    the main thread and only over Python's defaults (an ignored SIGINT, as in a
    background job, stays ignored).
    """

    def __init__(self):
        self.writing = False
        self.pending: BaseException | None = None
        self._old: dict = {}

    def __enter__(self):
        if threading.current_thread() is not threading.main_thread():
            return self
        defaults = {
            signal.SIGINT: signal.default_int_handler,
            signal.SIGTERM: signal.SIG_DFL,
        }
        for sig, default in defaults.items():
            if signal.getsignal(sig) is default:
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()

    def _handle(self, signum, frame):
        exc = Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()
        if self.writing:
            self.pending = exc
            return
        raise exc

    def write(self, writer, rec) -> None:
        """``writer.write(rec)`` with interrupts held until it is done."""
        self.writing = True
        try:
            writer.write(rec)
        finally:
            self.writing = False
        if self.pending is not None:
            exc, self.pending = self.pending, None
            raise exc


def run_batch(
    spec: BatchSpec,
    out,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
    command_line: str = "",
    on_field=None,
    force: bool = False,
) -> BatchOutcome:
    """Plan the fields of ``spec`` not yet in ``out`` and append them to it.

    Before the first field, the layout's start configuration and every targets file
    are checked (:func:`~astrobot_mnf.batch.preflight.check_batch_inputs`), and
    ``<out>.lock`` is taken so that no second run writes the same file.

    Parameters
    ----------
    spec : BatchSpec
        The batch (layout, fields, seed, configuration, sweep).
    out : str or Path
        Batch HDF5 file; created, or resumed when it exists with the same settings.
    workers : int, optional
        Processes (default: the core count). ``1`` without a scheduler plans in
        this process.
    scheduler : str, optional
        ``None``: local process pool; ``"local"``: a Dask LocalCluster;
        ``"tcp://HOST:PORT"``: an existing Dask scheduler.
    quiet : bool
        No progress output.
    command_line : str
        Stored in the file's attributes.
    on_field : callable, optional
        Called with each written :class:`~astrobot_mnf.store.batch_file.FieldRecord`.
    force : bool
        Accept targets files made for another layout.

    Returns
    -------
    BatchOutcome

    Raises
    ------
    InputError
        Bad layout start or targets file, ``out`` in use by another run, not a
        batch file, made with other settings, or a planned field's targets file
        changed since.
    Terminated
        On SIGTERM (after the field being written, if any, is complete).
    KeyboardInterrupt
        On SIGINT, likewise.
    """
    t0 = time.perf_counter()
    workers = workers or os.cpu_count() or 1
    digests = preflight.check_batch_inputs(spec, force)
    jobs = spec.jobs()
    attrs = {
        "command_line": command_line,
        "spec_json": json.dumps(spec.to_dict()),
        "layout_json": json.dumps(spec.layout),
        "sweep_names": json.dumps(spec.sweep_names),
        "kind": spec.kind,
    }
    identity = preflight.resume_identity(spec)
    connection = engines.DaskConnection(scheduler, workers) if scheduler else None
    with (
        _Signals() as signals,
        BatchLock(out),
        _connected_first(connection, out),
        BatchWriter(out, identity, attrs, spec.sweep, len(jobs), spec.job_kind.columns) as writer,
    ):
        preflight.check_finished_targets(writer.f, spec, digests)
        todo = [j for j in jobs if j.job not in writer.finished]
        skipped = len(jobs) - len(todo)
        run = _Run(spec, workers, scheduler, quiet, signals, writer, digests, on_field, connection)
        planned = _plan(run, todo, total=len(jobs))
    return BatchOutcome(
        total=len(jobs), skipped=skipped, planned=planned, wall_s=time.perf_counter() - t0
    )


def _connected_first(connection, out):
    """With ``--scheduler`` and no batch file yet: connect now, before the file is created.

    A scheduler that cannot be reached then raises its one line (``InputError``)
    with no file left behind (the lock file goes with the lock). A batch file that
    exists is resumed as before: the connection is made when there are fields to
    plan. Returns the context manager that closes the connection (or a no-op).
    """
    if connection is None:
        return contextlib.nullcontext()
    if not os.path.lexists(out):
        connection.open()
    return connection


@dataclass(frozen=True)
class _Run:
    """What planning and storing the jobs of one :func:`run_batch` call needs."""

    spec: BatchSpec
    workers: int
    scheduler: str | None
    quiet: bool
    signals: _Signals
    writer: BatchWriter
    digests: list
    on_field: Callable | None
    connection: engines.DaskConnection | None = None


def _plan(run: _Run, todo: list, total: int) -> int:
    """Solve the ``todo`` jobs of ``total`` and write each as it comes; how many were."""
    ctx = engines.SolveContext.of(run.spec)
    stream = engines.stream(run.spec.layout, ctx, todo, run.workers, run.scheduler, run.connection)
    bar = progress_bar(total, initial=total - len(todo), quiet=run.quiet)
    planned = 0
    try:
        for rec in stream:
            if run.digests:
                rec.summary[preflight.DIGEST_KEY] = run.digests[rec.field]
            run.signals.write(run.writer, rec)
            planned += 1
            bar.update(1)
            if run.on_field is not None:
                run.on_field(rec)
    finally:
        bar.close()
        close = getattr(stream, "close", None)
        if close is not None:
            close()
    return planned
