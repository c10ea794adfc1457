"""The field kind of batch job: plan one field, random from its seed or from a targets file.

The default kind (``astrobot-mnf batch``). The field seed ``job.seed`` is also the
planner seed, so a job plans the field ``astrobot-mnf run LAYOUT --seed <job.seed>``
plans (same settings given); the swept values are ``RunConfig`` settings.
"""

from __future__ import annotations

import importlib

import numpy as np

from astrobot_mnf.batch.kinds import JobKind, register
from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_file import SUMMARY_COLUMNS, FieldRecord


def check_spec(spec) -> None:
    """Validate the field part of a :class:`~astrobot_mnf.batch.jobs.BatchSpec`.

    Raises
    ------
    InputError
        ``assign`` settings are given (they belong to assignment batches).
    """
    if spec.assign:
        raise InputError("assign: assignment settings given to a field batch")
    if spec.export:
        raise InputError("export: trajectory settings given to a batch without --trajectories")


def record_from_result(res, job, keep_paths: bool) -> FieldRecord:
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


def solve_field(model, spec, job, config) -> FieldRecord:
    """Plan one field with ``spec.solver`` (the worker of this kind).

    Parameters
    ----------
    model : CollisionModel
        Of the batch's layout, with the job's buffer.
    spec : BatchSpec
        Solver module and whether to keep paths.
    job : FieldJob
        The field: seed or targets file, swept settings.
    config : RunConfig
        The base configuration with the swept settings, seeded with ``job.seed``.

    Returns
    -------
    FieldRecord
    """
    return record_from_result(plan_job(model, spec, job, config), job, spec.keep_paths)


def plan_job(model, spec, job, config):
    """The ``FieldOutcome`` of one field job (:func:`solve_field`'s parameters)."""
    solver = importlib.import_module(spec.solver)
    if job.targets:
        from astrobot_mnf.targets import assign_targets, load_targets

        return solver.plan_field(model, assign_targets(model, load_targets(job.targets)), config)
    return solver.run_random_field(model, job.seed, config)


KIND = register(
    JobKind(
        name="field",
        check=check_spec,
        solve=solve_field,
        columns=SUMMARY_COLUMNS,
        report="astrobot_mnf.viz.report",
        in_identity=False,
    )
)
