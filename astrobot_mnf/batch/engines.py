"""Where jobs are solved: in-process, a local process pool, or Dask distributed.

Every engine runs the same worker function, :func:`solve`, which hands the job to
its kind (:class:`~astrobot_mnf.batch.kinds.JobKind`), and yields
:class:`~astrobot_mnf.store.batch_file.FieldRecord` objects as jobs complete; the caller
(one process) writes them. Workers build the :class:`CollisionModel` once per layout
and keep it, because building neighbour lists costs more than a small field.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import signal
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

from astrobot_mnf.batch import pool
from astrobot_mnf.batch.jobs import BatchSpec, FieldJob
from astrobot_mnf.batch.kinds import JobKind
from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_file import FieldRecord


@dataclass(frozen=True)
class SolveContext:
    """What every job of a batch shares, apart from the layout (sent once per worker).

    Attributes
    ----------
    layout_key : str
        Digest of the layout (:func:`layout_key`), naming it in the worker's model cache.
    spec : BatchSpec
        The batch's specification, its layout left out.
    kind : JobKind
        What one job does (``spec.job_kind``).
    """

    layout_key: str
    spec: BatchSpec
    kind: JobKind

    @classmethod
    def of(cls, spec: BatchSpec) -> SolveContext:
        """The context of ``spec``'s jobs."""
        # the layout travels to each worker once, not with every job
        lean = dataclasses.replace(spec, layout={})
        return cls(layout_key=layout_key(spec.layout), spec=lean, kind=spec.job_kind)


def layout_key(layout: dict) -> str:
    """A digest of the layout dictionary, naming it in the per-process model cache."""
    return hashlib.sha256(json.dumps(layout, sort_keys=True).encode()).hexdigest()[:16]


_LAYOUTS: dict = {}  # layout_key -> Layout, per worker process (one batch's layout)
_POOL_LAYOUT: dict = {}


def _model(key: str, layout: dict, buffer: float = 0.0):
    """The batch layout's collision model, from the package's one model cache."""
    from astrobot_mnf.collision.cache import collision_model

    if key not in _LAYOUTS:
        from astrobot_mnf.layout import layout_from_dict

        _LAYOUTS.clear()  # one layout at a time is all a batch needs
        _LAYOUTS[key] = layout_from_dict(layout)
    return collision_model(_LAYOUTS[key], buffer)


def solve(layout: dict, ctx: SolveContext, job: FieldJob) -> FieldRecord:
    """Solve one job with its kind's solver (the worker function of every engine).

    Parameters
    ----------
    layout : dict
        Layout dictionary (the model is cached per process by ``ctx.layout_key``).
    ctx : SolveContext
        The specification and the kind.
    job : FieldJob
        The job: seed or targets file, swept settings.

    Returns
    -------
    FieldRecord
    """
    from astrobot_mnf.coordination.config import RunConfig

    # the job seed seeds the planner too (``run --seed <job.seed>`` plans the same field)
    swept = ctx.kind.run_params(job.params)
    config = RunConfig.from_dict({**ctx.spec.config, **swept, "seed": job.seed})
    model = _model(ctx.layout_key, layout, config.buffer_mm)
    return ctx.kind.solve(model, ctx.spec, job, config)


def _keep_layout(layout: dict) -> None:
    _POOL_LAYOUT.clear()
    _POOL_LAYOUT["layout"] = layout


def _pool_solve(ctx: SolveContext, job: FieldJob) -> FieldRecord:
    return solve(_POOL_LAYOUT["layout"], ctx, job)


def run_inline(layout: dict, ctx: SolveContext, jobs: Iterable[FieldJob]) -> Iterator:
    """Solve the jobs one after another in this process (``--workers 1``)."""
    for job in jobs:
        yield solve(layout, ctx, job)


def run_pool(
    layout: dict, ctx: SolveContext, jobs: Iterable[FieldJob], workers: int
) -> Iterator[FieldRecord]:
    """Solve the jobs on the local process pool (:mod:`.pool`), yielding each as it completes.

    A field whose worker process dies (out of memory, ``kill -9``) is planned again
    on a new worker; one whose worker dies ``pool.MAX_ATTEMPTS`` times is given up,
    and :class:`~astrobot_mnf.batch.pool.WorkerLost` naming it is raised once every
    other field has been yielded.
    """
    jobs = list(jobs)
    tasks = [(ctx, job) for job in jobs]
    results = pool.imap_unordered(_pool_solve, tasks, workers, _keep_layout, (layout,))
    try:
        yield from results
    except pool.WorkerLost as exc:
        raise pool.WorkerLost(_lost_message(jobs, exc), exc.tasks, exc.causes) from None
    finally:
        results.close()


def _lost_message(jobs: list, exc: pool.WorkerLost) -> str:
    """:class:`~astrobot_mnf.batch.pool.WorkerLost` in terms of the batch's fields."""
    keep = "the finished fields are kept in the batch file"
    if not exc.tasks:
        return f"{exc}; {keep}: rerun the same command to resume"
    lost = [jobs[i] for i in exc.tasks]
    first = lost[0]
    which = f"targets {first.targets}" if first.targets else f"seed {first.seed}"
    causes = ", ".join(exc.causes.get(exc.tasks[0], ()))
    hint = "; the out-of-memory killer sends SIGKILL" if "SIGKILL" in causes else ""
    if len(lost) == 1:
        what, it, them, how = f"job {first.job}, {which}", "it", "it", causes
    else:
        names = ", ".join(str(j.job) for j in lost[:5]) + (", ..." if len(lost) > 5 else "")
        what, it, them = f"jobs {names}", "each", "them"
        how = f"job {first.job}, {which}: {causes}"
    return (
        f"{len(lost)} of {len(jobs)} fields given up ({what}): the worker process planning "
        f"{it} died {pool.MAX_ATTEMPTS} times ({how}{hint}); the other fields are kept in "
        f"the batch file, and rerunning the same command tries {them} again"
    )


def stream(
    layout: dict,
    ctx: SolveContext,
    jobs: list,
    workers: int,
    scheduler: str | None,
    connection: DaskConnection | None = None,
) -> Iterator[FieldRecord]:
    """The records of ``jobs`` from the engine the options choose, as they complete.

    ``scheduler`` set: Dask (:func:`run_dask`, on ``connection`` when given); else
    ``workers == 1`` or a single job: this process; else a local pool of at most one
    worker per job.
    """
    if not jobs:
        return iter(())
    if scheduler:
        return run_dask(layout, ctx, jobs, scheduler, workers, connection)
    if workers == 1 or len(jobs) == 1:
        return run_inline(layout, ctx, jobs)
    return run_pool(layout, ctx, jobs, min(workers, len(jobs)))


#: How long ``Client("tcp://...")`` waits for the scheduler before ``--scheduler`` fails.
CONNECT_TIMEOUT = "10s"


class DaskConnection:
    """A Dask client (and, for ``local``, its ``LocalCluster``), opened once on demand.

    ``run_batch`` opens it before it creates a new batch file, so that a scheduler
    that cannot be reached leaves no file behind; :func:`run_dask` opens it itself
    otherwise. :meth:`close` is idempotent; leaving the ``with`` block closes it.
    """

    def __init__(self, scheduler: str, workers: int):
        self.scheduler = scheduler
        self.workers = workers
        self.client = None
        self.cluster = None
        self.quiet = _QuietDask()

    def open(self):
        """The client, connecting first if needed.

        Raises
        ------
        InputError
            ``distributed`` is missing, or the scheduler cannot be reached (one line).
        """
        if self.client is not None:
            return self.client
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise InputError(
                "--scheduler needs dask[distributed] (pip install 'astrobot-mnf[dask]')"
            ) from None
        try:
            if self.scheduler == "local":
                # Workers spawned while SIGINT is ignored keep ignoring it (Python leaves
                # an ignored SIGINT alone at start-up): Ctrl-C reaches the whole process
                # group, and only this process should decide what stops.
                # Their warnings about cancelled tasks would flood the terminal after an
                # interrupt; errors still show (the environment reaches spawned workers).
                with _sigint_ignored(), _env(DASK_LOGGING__DISTRIBUTED="error"):
                    self.cluster = LocalCluster(
                        n_workers=self.workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        host="127.0.0.1",
                    )
                self.client = Client(self.cluster)
            else:
                self.client = Client(self.scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            self.close()
            raise InputError(f"--scheduler: cannot connect to {self.scheduler!r} ({exc})") from None
        except BaseException:  # Ctrl-C while connecting: no cluster left running
            self.quiet.silence()
            self.close()
            raise
        return self.client

    def close(self) -> None:
        """Close the client, then the cluster (quietly after an interrupt; see below)."""
        # Closing a cluster whose tasks are cancelled logs pages of warnings and
        # tracebacks from distributed; the interrupted user gets one line instead.
        client, cluster, self.client, self.cluster = self.client, self.cluster, None, None
        if client is not None:
            _close_quietly(client, self.quiet)
        if cluster is not None:
            _close_quietly(cluster, self.quiet)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if exc[0] is not None:
            self.quiet.silence()
        self.close()


def run_dask(
    layout: dict,
    ctx: SolveContext,
    jobs: Iterable[FieldJob],
    scheduler: str,
    workers: int,
    connection: DaskConnection | None = None,
) -> Iterator[FieldRecord]:
    """Plan the fields on Dask distributed, yielding each as it completes.

    Parameters
    ----------
    scheduler : str
        ``tcp://HOST:PORT`` of a running scheduler, or ``local`` to start a
        ``LocalCluster`` of ``workers`` single-threaded processes on loopback.
    connection : DaskConnection, optional
        Already made (or to be made) by the caller; closed here when the generator
        ends, like one made here.
    """
    conn = connection if connection is not None else DaskConnection(scheduler, workers)
    try:
        client = conn.open()
        from distributed import as_completed

        # The layout travels to each worker once, not with every field.
        lay = client.scatter(layout, broadcast=True, hash=False)
        tag = os.urandom(4).hex()
        futs = [
            client.submit(solve, lay, ctx, job, key=f"astrobot-field-{tag}-{job.job}", pure=False)
            for job in jobs
        ]
        for fut in as_completed(futs):
            rec = fut.result()
            fut.release()
            yield rec
    finally:
        conn.close()


class _QuietDask:
    """Silence ``distributed``'s loggers for the rest of the process (at close)."""

    NAMES = ("distributed", "tornado", "asyncio")

    def silence(self) -> None:
        import logging

        for name in self.NAMES:
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def _close_quietly(obj, quiet: _QuietDask) -> None:
    import contextlib
    import sys

    interrupted = sys.exc_info()[0] is not None
    if interrupted:
        quiet.silence()
    with _sigint_ignored(), contextlib.suppress(Exception):
        obj.close()


class _sigint_ignored:
    """Ignore SIGINT inside the block (main thread only; elsewhere a no-op)."""

    def __enter__(self):
        import threading

        self._old = None
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, signal.SIG_IGN)
        return self

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


class _env:
    """Set environment variables inside the block, restoring them after."""

    def __init__(self, **values):
        self.values = values

    def __enter__(self):
        self._old = {k: os.environ.get(k) for k in self.values}
        os.environ.update(self.values)
        return self

    def __exit__(self, *exc):
        for k, v in self._old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
