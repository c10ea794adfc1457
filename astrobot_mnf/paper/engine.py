"""A small parallel, resumable runner for the paper tables: one JSON file per seed.

``run_seeds(table, seeds, workers, out)`` writes ``out/table{T}/seed_{S:04d}.json``
for every seed not already there (written atomically: a killed run leaves no
half file, and a rerun picks up where it stopped). Workers are started with the
``forkserver`` method, limited to one BLAS thread each, and watch the parent's
pid: if the parent dies (Ctrl-C, kill), they exit; on Ctrl-C the parent cancels
what is queued and terminates the workers before it returns.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from astrobot_mnf.errors import InputError
from astrobot_mnf.threads import limit_threads


def seed_path(out: str | Path, table: int, seed: int) -> Path:
    """Where one seed's result lives."""
    return Path(out) / f"table{table}" / f"seed_{seed:04d}.json"


def _write_atomic(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(data))
    os.replace(tmp, path)


def _watch_parent(parent: int) -> None:
    """Worker initializer: exit as soon as the parent process is gone."""
    limit_threads()  # numpy would otherwise oversubscribe the cores

    def watch():
        while True:
            try:
                os.kill(parent, 0)
            except OSError:
                os._exit(1)
            time.sleep(1.0)

    threading.Thread(target=watch, daemon=True).start()


def _task(table: int, seed: int, options: dict, path: str) -> int:
    from astrobot_mnf.paper.experiment import run_seed

    _write_atomic(Path(path), run_seed(table, seed, options))
    return seed


def _read_current(path: Path, options: dict | None) -> dict | None:
    """The seed file at ``path`` if it exists and was made with ``options`` (any options
    when None), else None (missing, unreadable or stale: run it again)."""
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if options is None or data.get("options") == options else None


def pending(table: int, seeds, out, options: dict | None = None) -> list[int]:
    """The seeds of ``seeds`` without a result file in ``out`` made with ``options``.

    ``options=None`` accepts any existing file.
    """
    return [s for s in seeds if _read_current(seed_path(out, table, s), options) is None]


def run_seeds(
    table: int, seeds, workers: int, out, options: dict, log=sys.stderr, task=None
) -> list[int]:
    """Run every pending seed; returns the seeds run now.

    Parameters
    ----------
    table : int
        1 or 2.
    seeds : iterable of int
    workers : int
        Worker processes (1 runs in this process).
    out : path
        Results folder.
    options : dict
        Passed to :func:`astrobot_mnf.paper.experiment.run_seed`.
    log : file
        Progress lines go here.
    task : callable, optional
        ``task(table, seed, options, path)`` that writes one seed's file; a picklable
        module-level function (tests use a cheap one). Default: the paper's seed run.
    """
    task = task or _task
    if table not in (1, 2):
        raise InputError(f"table: expected 1 or 2, got {table!r}")
    todo = pending(table, seeds, out, options)
    t0 = time.perf_counter()
    if workers == 1:
        for k, s in enumerate(todo):
            task(table, s, options, str(seed_path(out, table, s)))
            log.write(f"table {table}: seed {s} done ({k + 1}/{len(todo)}, "
                      f"{time.perf_counter() - t0:.0f} s)\n")  # fmt: skip
        return todo
    ctx = mp.get_context("forkserver")
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_watch_parent, initargs=(os.getpid(),)
    )
    done = 0
    try:
        futures = {
            pool.submit(task, table, s, options, str(seed_path(out, table, s))): s for s in todo
        }
        remaining = set(futures)
        while remaining:
            finished, remaining = wait(remaining, return_when=FIRST_COMPLETED)
            for f in finished:
                f.result()  # re-raise a worker's error here
                done += 1
                log.write(f"table {table}: seed {futures[f]} done ({done}/{len(todo)}, "
                          f"{time.perf_counter() - t0:.0f} s)\n")  # fmt: skip
    except BaseException:
        _terminate(pool)
        raise
    pool.shutdown(wait=True)
    return todo


def _terminate(pool: ProcessPoolExecutor) -> None:
    """Cancel queued work and end every worker now (Ctrl-C or an error)."""
    procs = list(getattr(pool, "_processes", {}).values())  # no public handle exists
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)


def load(table: int, seeds, out, options: dict | None = None) -> list[dict]:
    """The result files of ``seeds`` that exist (made with ``options``), in seed order."""
    rows = (_read_current(seed_path(out, table, s), options) for s in seeds)
    return [r for r in rows if r is not None]
