"""One job of an assignment batch: a random catalog, assigned and planned, as a batch record.

An assignment batch (the batch kind :data:`KIND`, ``astrobot-mnf assign-batch``)
sweeps ``density`` (catalog targets per robot) and ``method`` (``ilp``, ``greedy``)
over ``fields`` field seeds, on the batch engine (inline, process pool or Dask;
resumable; one HDF5 file). The job seed ``S`` draws the catalog,
``random_catalog(layout, catalog_size(density, robots), S)`` (uniform over the
focal plane, integer weights 1-3), and seeds the planner; so the ILP and greedy
jobs of one field number and density solve the same catalog (a paired comparison).
The job runs :func:`~astrobot_mnf.assignment.assign_catalog` exactly as
``astrobot-mnf assign`` does (solve, fill, plannability loop). Importing this module
registers the kind (``astrobot_mnf.batch.kinds``).
"""

from __future__ import annotations

import math
import time
from dataclasses import fields

import numpy as np

from astrobot_mnf.assignment.assign import IDLE_REASONS, METHODS, AssignConfig, assign_catalog
from astrobot_mnf.assignment.catalog import random_catalog
from astrobot_mnf.assignment.problem import build_problem
from astrobot_mnf.batch.jobs import BatchSpec
from astrobot_mnf.batch.kinds import JobKind, register
from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_file import SUMMARY_COLUMNS, FieldRecord

#: Summary columns of an assignment batch (the keys of :func:`summary_row`).
ASSIGNMENT_COLUMNS = (
    *SUMMARY_COLUMNS[:4],
    *((n, "i8") for n in ("robots", "catalog", "reachable", "candidates", "conflicts")),
    ("assigned", "i8"),
    ("assigned_fraction", "f8"),
    *((n, "f8") for n in ("weight", "weight_upper_bound", "gap", "solver_gap")),
    ("status", "str"),
    ("robots_used", "i8"),
    ("idle", "i8"),
    *((f"idle_{r}", "i8") for r in ("offline", "no_reachable_target", "obstacles")),
    *((f"idle_{r}", "i8") for r in ("given_up", "targets_taken", "all_conflicting")),
    ("idle_unexplained", "i8"),
    ("planned_completeness", "f8"),
    ("collisions", "i8"),
    ("rounds", "i8"),
    ("given_up", "i8"),
    *((n, "f8") for n in ("build_s", "solve_s", "plan_s", "wall_s")),
)

#: The swept settings of an assignment batch, in this order.
SWEEP = ("density", "method")


def catalog_size(density: float, robots: int) -> int:
    """Catalog targets for ``density`` targets per robot (at least one)."""
    return max(1, int(round(float(density) * robots)))


def check_spec(spec) -> None:
    """Validate the assignment part of a :class:`~astrobot_mnf.batch.jobs.BatchSpec`.

    Raises
    ------
    InputError
        The sweep is not ``density`` then ``method``, a density is not a finite
        number > 0, a method is unknown, target files are given, or ``assign``
        holds a setting :class:`AssignConfig` refuses (``method`` included: it is swept).
    """
    if tuple(spec.sweep_names) != SWEEP:
        raise InputError(f"sweep: an assignment batch sweeps {', '.join(SWEEP)}")
    densities, methods = (tuple(v) for _, v in spec.sweep)
    if not densities or not methods:
        raise InputError("--densities/--methods: at least one value each")
    for d in densities:
        if isinstance(d, bool) or not isinstance(d, int | float) or not math.isfinite(d) or d <= 0:
            raise InputError(f"--densities: each must be a number > 0, got {d!r}")
    for m in methods:
        if m not in METHODS:
            raise InputError(f"--methods: expected {' or '.join(METHODS)}, got {m!r}")
    if spec.targets:
        raise InputError("--targets-dir: an assignment batch draws its own catalogs")
    known = {f.name for f in fields(AssignConfig)} - {"method"}
    extra = sorted(set(spec.assign) - known)
    if extra:
        raise InputError(f"assign: unknown or swept setting {extra[0]!r}")
    AssignConfig(**spec.assign)


def _idle_counts(idle: np.ndarray) -> dict:
    return {f"idle_{r}": int(np.count_nonzero(idle == r)) for r in IDLE_REASONS}


def summary_row(result, build_s: float) -> dict:
    """The batch summary entries of one :class:`~astrobot_mnf.assignment.AssignResult`.

    Keys are :data:`ASSIGNMENT_COLUMNS` past the job identity; an
    unplanned result has ``planned_completeness`` None and ``collisions`` -1.
    """
    s = result.summary()
    online = int(np.count_nonzero(~result.problem.model.arrays.offline))
    plan_s = float(sum(h["plan_wall_s"] for h in s["rounds_detail"]))
    keys = ("robots", "catalog", "reachable", "conflicts", "assigned", "weight")
    keys += ("weight_upper_bound", "gap", "solver_gap", "status", "robots_used", "rounds")
    return {
        **{k: s[k] for k in keys},
        "candidates": s["usable_candidates"],
        "assigned_fraction": s["assigned"] / max(online, 1),
        "idle": len(s["idle_robots"]),
        **_idle_counts(result.idle),
        "planned_completeness": s["planned_completeness"],
        "collisions": -1 if s["collisions"] is None else s["collisions"],
        "given_up": len(s["given_up"]),
        "build_s": build_s,
        "solve_s": s["timings"]["solve_s"],
        "plan_s": plan_s,
        "wall_s": build_s + s["wall_s"],
    }


def field_arrays(result) -> dict:
    """Per-robot datasets of a job: the planned field's, ``catalog_index``, ``idle_reason``.

    ``catalog_index`` is the catalog row each robot observes (-1: none), ``idle_reason``
    an :data:`IDLE_REASONS` key or ``""`` (ASCII bytes in the file).
    """
    p = result.problem
    index = np.full(p.n_robots, -1, dtype=np.int64)
    index[p.cands.robot[result.choice]] = p.cands.target[result.choice]
    out = result.loop.outcome.arrays() if result.loop is not None else {}
    out.setdefault("robot_ids", np.asarray(p.model.arrays.ids))
    out["catalog_index"] = index
    out["idle_reason"] = np.array([str(r) for r in result.idle], dtype="S")
    return out


def solve_job(model, spec, job, run_config) -> FieldRecord:
    """Draw the job's catalog, assign and plan it; the batch engine's worker for this kind.

    Parameters
    ----------
    model : CollisionModel
        Of the batch's layout (cached per worker process by the engine).
    spec : BatchSpec
        Its ``assign`` holds the :class:`AssignConfig` settings besides the method.
    job : FieldJob
        ``params`` holds ``density`` and ``method``; ``seed`` draws the catalog.
    run_config : RunConfig
        Planner settings, seeded with ``job.seed``.

    Returns
    -------
    FieldRecord
    """
    density, method = float(job.params["density"]), str(job.params["method"])
    config = AssignConfig(method=method, **spec.assign)
    catalog = random_catalog(model.layout, catalog_size(density, model.n_robots), job.seed)
    t0 = time.perf_counter()
    problem = build_problem(model, catalog, margin=config.margin_mm)
    build_s = time.perf_counter() - t0
    result = assign_catalog(model, catalog, config, run_config, problem=problem)
    ident = {"job": job.job, "field": job.field, "combo": job.combo, "seed": job.seed}
    summary = {**ident, **summary_row(result, build_s)}
    summary.update({f"param_{k}": v for k, v in job.params.items()})
    return FieldRecord(
        **ident,
        targets="",
        params=dict(job.params),
        arrays=field_arrays(result),
        summary=summary,
    )


KIND = register(
    JobKind(
        name="assignment",
        check=check_spec,
        solve=solve_job,
        columns=ASSIGNMENT_COLUMNS,
        report="astrobot_mnf.viz.report_assignment",
        sweeps_config=False,
    )
)


def make_spec(layout, densities, methods, n_fields: int, seed: int = 0, **assign) -> BatchSpec:
    """The :class:`~astrobot_mnf.batch.jobs.BatchSpec` of an assignment batch.

    Parameters
    ----------
    layout : Layout
    densities : sequence of float
        Catalog targets per robot (> 0).
    methods : sequence of str
        ``ilp`` and/or ``greedy``.
    n_fields : int
        Catalogs (field seeds) per density and method.
    seed : int
        Batch seed.
    **assign
        :class:`AssignConfig` settings (``time_limit_s``, ``max_rounds``, ``plan``, ...).
    """
    from astrobot_mnf.layout import layout_to_dict

    sweep = (("density", tuple(densities)), ("method", tuple(methods)))
    return BatchSpec(
        layout=layout_to_dict(layout),
        fields=n_fields,
        seed=seed,
        sweep=sweep,
        kind=KIND.name,
        assign=dict(assign),
    )
