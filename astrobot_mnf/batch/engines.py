"""Where fields are planned: in-process, a local process pool, or Dask distributed.

Every engine runs the same worker function, :func:`solve`, and yields
:class:`~astrobot_mnf.store.batch_file.FieldRecord` objects as fields complete; the caller
(one process) writes them. Workers build the :class:`CollisionModel` once per layout
and keep it, because building neighbour lists costs more than a small field.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import multiprocessing
import os
import signal
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass

import numpy as np

from astrobot_mnf.batch.jobs import FieldJob
from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_file import FieldRecord


@dataclass(frozen=True)
class SolveContext:
    """What every field of a batch shares, apart from the layout (sent once)."""

    layout_key: str
    solver: str
    config: dict
    keep_paths: bool
    kind: str = "field"
    assign: dict | None = None


def layout_key(layout: dict) -> str:
    """A digest of the layout dictionary, naming it in the per-process model cache."""
    return hashlib.sha256(json.dumps(layout, sort_keys=True).encode()).hexdigest()[:16]


_MODELS: dict = {}  # layout_key -> CollisionModel, per worker process
_POOL_LAYOUT: dict = {}


def _model(key: str, layout: dict, buffer: float = 0.0):
    if (key, buffer) not in _MODELS:
        from astrobot_mnf.collision import CollisionModel
        from astrobot_mnf.layout import layout_from_dict

        _MODELS.clear()  # one layout at a time is all a batch needs
        _MODELS[key, buffer] = CollisionModel(layout_from_dict(layout), buffer=buffer)
    return _MODELS[key, buffer]


def record_from_result(res, job: FieldJob, keep_paths: bool) -> FieldRecord:
    """Turn a solver's ``FieldOutcome`` into what the writer stores.

    The summary row is ``res.summary()``'s scalar entries (``outcome.SCALARS``), the
    datasets ``res.arrays()``: the same names and meanings as a single-run result file.
    """
    from astrobot_mnf.coordination.outcome import SCALARS

    arrays = res.arrays()
    if keep_paths:
        arrays["paths"] = np.degrees(np.asarray(res.paths))
    full = res.summary()
    summary = {
        "job": job.job,
        "field": job.field,
        "combo": job.combo,
        "seed": job.seed,
        "targets_file": job.targets or "",
        **{k: full[k] for k in SCALARS},
    }
    summary.update({f"param_{k}": v for k, v in job.params.items()})
    return FieldRecord(
        job=job.job,
        field=job.field,
        combo=job.combo,
        seed=job.seed,
        targets=job.targets or "",
        params=dict(job.params),
        arrays=arrays,
        summary=summary,
    )


def solve(layout: dict, ctx: SolveContext, job: FieldJob) -> FieldRecord:
    """Plan one field, or assign one catalog (the worker function of every engine).

    The field seed ``job.seed`` is also the planner seed, so the field is the one
    ``astrobot-mnf run LAYOUT --seed <job.seed>`` plans (same settings given).

    Parameters
    ----------
    layout : dict
        Layout dictionary (the model is cached per process by ``ctx.layout_key``).
    ctx : SolveContext
        Solver module, base configuration, whether to keep paths.
    job : FieldJob
        The field: seed or targets file, swept settings.

    Returns
    -------
    FieldRecord
    """
    from astrobot_mnf.coordination.config import RunConfig

    if ctx.kind == "assignment":  # a random catalog, assigned and planned
        from astrobot_mnf.assignment.batch_job import solve_job

        config = RunConfig.from_dict({**ctx.config, "seed": job.seed})
        model = _model(ctx.layout_key, layout, config.buffer_mm)
        return solve_job(model, job, config, ctx.assign or {})
    config = RunConfig.from_dict({**ctx.config, **job.params, "seed": job.seed})
    model = _model(ctx.layout_key, layout, config.buffer_mm)
    solver = importlib.import_module(ctx.solver)
    if job.targets:
        from astrobot_mnf.targets import assign_targets, load_targets

        res = solver.plan_field(model, assign_targets(model, load_targets(job.targets)), config)
    else:
        res = solver.run_random_field(model, job.seed, config)
    return record_from_result(res, job, ctx.keep_paths)


def _pool_init(layout: dict, parent_pid: int | None = None) -> None:
    # Ctrl-C goes to the whole process group; the parent alone decides what stops.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # SIGTERM from the parent's cleanup ends a worker at once, mid-field.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _POOL_LAYOUT.clear()
    _POOL_LAYOUT["layout"] = layout
    if parent_pid is not None:
        from astrobot_mnf.orphans import exit_with_parent, set_parent_death_signal

        # die with the forkserver (our parent), which dies with the batch process
        if set_parent_death_signal() and os.getppid() == 1:
            os._exit(1)
        exit_with_parent(parent_pid)


def _pool_solve(ctx: SolveContext, job: FieldJob) -> FieldRecord:
    return solve(_POOL_LAYOUT["layout"], ctx, job)


def run_inline(layout: dict, ctx: SolveContext, jobs: Iterable[FieldJob]) -> Iterator:
    """Plan the fields one after another in this process (``--workers 1``)."""
    for job in jobs:
        yield solve(layout, ctx, job)


def run_pool(
    layout: dict, ctx: SolveContext, jobs: Iterable[FieldJob], workers: int
) -> Iterator[FieldRecord]:
    """Plan the fields on a local process pool, yielding each as it completes.

    At most ``2 * workers`` fields are in flight, so results (with paths, large)
    never pile up in memory.
    """
    jobs = list(jobs)
    # Not fork: forked workers would inherit the open batch file, and with it its
    # lock, which would then outlive a killed parent until the orphans exit.
    from astrobot_mnf import orphans

    ctx_mp = multiprocessing.get_context("forkserver")
    # a forkserver started from here dies with this process (see astrobot_mnf.orphans;
    # a light module, imported first, so that this holds from the forkserver's start)
    os.environ[orphans.ENV_BATCH_PID] = str(os.getpid())
    ctx_mp.set_forkserver_preload(["astrobot_mnf.orphans", "__main__"])
    ex = ProcessPoolExecutor(
        max_workers=workers,
        initializer=_pool_init,
        # workers are children of the forkserver, not of this process: they watch
        # this pid and exit when it is gone (kill -9 included), which in turn lets
        # the forkserver and the resource tracker exit
        initargs=(layout, os.getpid()),
        mp_context=ctx_mp,
    )
    pending, nxt = set(), 0
    try:
        while nxt < len(jobs) or pending:
            while nxt < len(jobs) and len(pending) < 2 * workers:
                pending.add(ex.submit(_pool_solve, ctx, jobs[nxt]))
                nxt += 1
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield fut.result()
        ex.shutdown(wait=True)
    finally:
        if pending or nxt < len(jobs):
            # Interrupted: workers ignore SIGINT, so stop them instead of waiting for
            # their current fields (which would be redone on resume anyway).
            procs = list((getattr(ex, "_processes", None) or {}).values())
            for proc in procs:
                proc.terminate()
            ex.shutdown(wait=False, cancel_futures=True)
            for proc in procs:  # reap them, so that none outlives this call
                proc.join(timeout=5)


def run_dask(
    layout: dict, ctx: SolveContext, jobs: Iterable[FieldJob], scheduler: str, workers: int
) -> Iterator[FieldRecord]:
    """Plan the fields on Dask distributed, yielding each as it completes.

    Parameters
    ----------
    scheduler : str
        ``tcp://HOST:PORT`` of a running scheduler, or ``local`` to start a
        ``LocalCluster`` of ``workers`` single-threaded processes on loopback.
    """
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise InputError(
            "--scheduler needs dask[distributed] (pip install 'astrobot-mnf[dask]')"
        ) from None
    cluster = None
    quiet = _QuietDask()
    try:
        if scheduler == "local":
            # Workers spawned while SIGINT is ignored keep ignoring it (Python leaves
            # an ignored SIGINT alone at start-up): Ctrl-C reaches the whole process
            # group, and only this process should decide what stops.
            # Their warnings about cancelled tasks would flood the terminal after an
            # interrupt; errors still show (the environment reaches spawned workers).
            with _sigint_ignored(), _env(DASK_LOGGING__DISTRIBUTED="error"):
                cluster = LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    host="127.0.0.1",
                )
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        if cluster is not None:
            _close_quietly(cluster, quiet)
        raise InputError(f"--scheduler: cannot connect to {scheduler!r} ({exc})") from None
    try:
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
        # Closing a cluster whose tasks are cancelled logs pages of warnings and
        # tracebacks from distributed; the interrupted user gets one line instead.
        _close_quietly(client, quiet)
        if cluster is not None:
            _close_quietly(cluster, quiet)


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
