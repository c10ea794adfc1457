"""``run_batch``: plan every unfinished field of a batch and store it, resumably."""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass

from astrobot_mnf.batch import engines
from astrobot_mnf.batch.jobs import BatchSpec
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


def run_batch(
    spec: BatchSpec,
    out,
    workers: int | None = None,
    scheduler: str | None = None,
    quiet: bool = False,
    command_line: str = "",
    on_field=None,
) -> BatchOutcome:
    """Plan the fields of ``spec`` not yet in ``out`` and append them to it.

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
        No progress bar.
    command_line : str
        Stored in the file's attributes.
    on_field : callable, optional
        Called with each written :class:`~astrobot_mnf.store.batch_file.FieldRecord`.

    Returns
    -------
    BatchOutcome

    Raises
    ------
    InputError
        ``out`` is not a batch file or was made with other settings.
    """
    t0 = time.perf_counter()
    workers = workers or os.cpu_count() or 1
    jobs = spec.jobs()
    attrs = {
        "command_line": command_line,
        "spec_json": json.dumps(spec.to_dict()),
        "layout_json": json.dumps(spec.layout),
        "sweep_names": json.dumps(spec.sweep_names),
    }
    with BatchWriter(out, spec.identity(), attrs, spec.sweep, len(jobs)) as writer:
        todo = [j for j in jobs if j.job not in writer.finished]
        skipped = len(jobs) - len(todo)
        ctx = engines.SolveContext(
            layout_key=engines.layout_key(spec.layout),
            solver=spec.solver,
            config=spec.config,
            keep_paths=spec.keep_paths,
        )
        if not todo:
            stream = iter(())
        elif scheduler:
            stream = engines.run_dask(spec.layout, ctx, todo, scheduler, workers)
        elif workers == 1 or len(todo) == 1:
            stream = engines.run_inline(spec.layout, ctx, todo)
        else:
            stream = engines.run_pool(spec.layout, ctx, todo, min(workers, len(todo)))
        bar = progress_bar(len(jobs), initial=skipped, quiet=quiet)
        planned = 0
        try:
            for rec in stream:
                writer.write(rec)
                planned += 1
                bar.update(1)
                if on_field is not None:
                    on_field(rec)
        finally:
            bar.close()
            close = getattr(stream, "close", None)
            if close is not None:
                close()
    return BatchOutcome(
        total=len(jobs), skipped=skipped, planned=planned, wall_s=time.perf_counter() - t0
    )
