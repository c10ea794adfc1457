"""A small parallel, resumable runner for the paper tables: one JSON file per seed.

``run_seeds(table, seeds, workers, out)`` writes ``out/table{T}/seed_{S:04d}.json``
(``out/sweep/...``, ``out/tuning/...``, ``out/sensitivity/...`` for the named runs
of :data:`RUNS`)
for every seed not already there (written atomically: a killed run leaves no
half file, and a rerun picks up where it stopped). The seeds run on the batch
engine's process pool (:mod:`astrobot_mnf.batch.pool`), each worker limited to one
BLAS thread: workers die with the parent (Ctrl-C, kill, ``kill -9``), and on Ctrl-C
the parent cancels what is queued and terminates the workers before it returns.
"""

from __future__ import annotations

import contextlib
import json
import time
from pathlib import Path

from astrobot_mnf import progress
from astrobot_mnf.atomic import write_text_atomic
from astrobot_mnf.errors import InputError
from astrobot_mnf.threads import limit_threads

#: The runs this engine knows: Table 1, Table 2, and the named runs below.
TABLES = (1, 2, "sweep", "tuning", "sensitivity")
#: The worker function of each named run (module, function), imported on first use.
RUNS = {
    "sweep": ("astrobot_mnf.paper.sweep", "sweep_seed"),
    "tuning": ("astrobot_mnf.paper.tuning", "tuning_seed"),
    "sensitivity": ("astrobot_mnf.paper.sensitivity", "sensitivity_seed"),
}


def seed_path(out: str | Path, table: int | str, seed: int) -> Path:
    """Where one seed's result lives."""
    folder = f"table{table}" if isinstance(table, int) else str(table)
    return Path(out) / folder / f"seed_{seed:04d}.json"


def _task(table: int | str, seed: int, options: dict, path: str) -> int:
    if table in RUNS:
        import importlib

        module, name = RUNS[table]
        run = getattr(importlib.import_module(module), name)
    else:
        from astrobot_mnf.paper.experiment import run_seed

        def run(seed, options):
            return run_seed(table, seed, options)

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(run(seed, options)))
    return seed


def _run_one(task, table: int, seed: int, options: dict, path: str) -> int:
    task(table, seed, options, path)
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


def pending(table: int | str, seeds, out, options: dict | None = None) -> list[int]:
    """The seeds of ``seeds`` without a result file in ``out`` made with ``options``.

    ``options=None`` accepts any existing file.
    """
    return [s for s in seeds if _read_current(seed_path(out, table, s), options) is None]


def run_seeds(
    table: int | str, seeds, workers: int, out, options: dict, log=None, task=None
) -> list[int]:
    """Run every pending seed; returns the seeds run now.

    Parameters
    ----------
    table : int or str
        1, 2 or ``"sweep"``.
    seeds : iterable of int
    workers : int
        Worker processes (1 runs in this process).
    out : path
        Results folder.
    options : dict
        Passed to :func:`astrobot_mnf.paper.experiment.run_seed`.
    log : file, optional
        A line per finished seed also goes here. Progress is announced as stage
        lines of the package logger (:func:`astrobot_mnf.progress.stage`): the command
        line shows them on stderr, repeated with the elapsed time at least every 10 s,
        and hides them with ``-q``.
    task : callable, optional
        ``task(table, seed, options, path)`` that writes one seed's file; a picklable
        module-level function (tests use a cheap one). Default: the paper's seed run.
    """
    task = task or _task
    if table not in TABLES:
        raise InputError(f"table: expected one of {TABLES}, got {table!r}")
    seeds = list(seeds)
    _results_folder(out, table)  # before any work: a worker would only raise there
    todo = pending(table, seeds, out, options)
    t0 = time.perf_counter()
    tasks = [(task, table, s, options, str(seed_path(out, table, s))) for s in todo]
    if workers == 1:
        finished = (_run_one(*t) for t in tasks)
    else:
        from astrobot_mnf.batch.pool import imap_unordered  # the batch package loads h5py

        # numpy in the workers would otherwise oversubscribe the cores
        finished = imap_unordered(_run_one, tasks, workers, initializer=limit_threads)
    _announce(table, todo, 0, workers, len(seeds) - len(todo))
    # closed on the way out, so that an error or Ctrl-C here ends the workers at once
    with contextlib.closing(finished):
        for k, s in enumerate(finished):
            if log is not None:
                log.write(f"{_name(table)}: seed {s} done ({k + 1}/{len(todo)}, "
                          f"{time.perf_counter() - t0:.0f} s)\n")  # fmt: skip
            _announce(table, todo, k + 1, workers, len(seeds) - len(todo))
    return todo


def _name(table: int | str) -> str:
    """``table 1``, ``table 2`` or ``sweep``, for progress lines."""
    return f"table {table}" if isinstance(table, int) else str(table)


def _results_folder(out, table: int | str) -> Path:
    """Create ``out/table{T}`` (``mkdir -p``) or refuse in one line; the folder.

    Raises
    ------
    InputError
        ``out`` (or ``out/table{T}``) exists and is not a directory, or cannot be
        created.
    """
    folder = seed_path(out, table, 0).parent
    for p in (Path(out), folder):
        if p.exists() and not p.is_dir():
            raise InputError("--out: exists and is not a directory", str(p))
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        why = exc.strerror or exc
        raise InputError(f"--out: cannot create {str(folder)!r} ({why})", str(out)) from None
    return folder


def _announce(table: int | str, todo: list, done: int, workers: int, kept: int) -> None:
    """The stage line of a table run: the seed running (one worker) or the count done."""
    table = _name(table)
    if done >= len(todo):
        if todo:
            progress.stage("%s: %d/%d seeds done, aggregating", table, done, len(todo))
        return
    resumed = f", {kept} already done" if kept else ""
    if workers == 1:
        progress.stage(
            "%s: seed %d running (%d/%d seeds done%s)",
            table, todo[done], done, len(todo), resumed,
        )  # fmt: skip
    else:
        progress.stage(
            "%s: %d/%d seeds done on %d workers%s",
            table, done, len(todo), workers, resumed,
        )  # fmt: skip


def load(table: int | str, seeds, out, options: dict | None = None) -> list[dict]:
    """The result files of ``seeds`` that exist (made with ``options``), in seed order."""
    rows = (_read_current(seed_path(out, table, s), options) for s in seeds)
    return [r for r in rows if r is not None]
