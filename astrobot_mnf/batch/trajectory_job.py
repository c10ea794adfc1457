"""The trajectory kind of batch job: plan a field, then export and verify its motion.

``astrobot-mnf batch LAYOUT --trajectories``: each job plans its field exactly as the
field kind does (:func:`~astrobot_mnf.batch.field_job.plan_job`), then builds the
hardware trajectories in the worker
(:func:`~astrobot_mnf.trajectories.build_trajectories`: shortened, simplified, timed
with every robot's own limits, verified as executed) and adds to the field's summary
row what the export report says: the executed motion time, the lower bound, their
ratio, the raw plan's ratio, the export's wall time, the points per joint and the
verification (:data:`EXPORT_COLUMNS`). The trajectories themselves are not stored.

``BatchSpec.export`` holds the export settings (``tolerance_deg``, ``shorten``,
``accel_deg_s2``); they are part of the resume identity.
"""

from __future__ import annotations

import math

from astrobot_mnf.batch.field_job import plan_job, record_from_result
from astrobot_mnf.batch.kinds import JobKind, register
from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_file import SUMMARY_COLUMNS, FieldRecord
from astrobot_mnf.trajectories.simplify import TOLERANCE_DEG
from astrobot_mnf.validation import positive

#: The summary columns the export adds to a field's (times in s, clearance in mm).
EXPORT_COLUMNS = (
    ("executed_motion_s", "f8"),
    ("lower_bound_s", "f8"),
    ("executed_ratio", "f8"),
    ("raw_ratio", "f8"),
    ("export_wall_s", "f8"),
    ("points_per_joint", "f8"),
    ("points_per_joint_max", "i8"),
    ("export_verified", "?"),
    ("export_min_clearance", "f8"),
)
#: The export settings and their defaults (those of ``astrobot-mnf run --trajectories``).
EXPORT_DEFAULTS = {"tolerance_deg": TOLERANCE_DEG, "shorten": True, "accel_deg_s2": None}


def export_settings(tolerance_deg=None, shorten=True, accel_deg_s2=None) -> dict:
    """The ``BatchSpec.export`` of these settings, validated (``None``: the default).

    Raises
    ------
    InputError
        Naming the command-line option (``--tolerance``, ``--accel``) and the value.
    """
    tol = TOLERANCE_DEG if tolerance_deg is None else tolerance_deg
    positive("--tolerance", tol, strict=False)
    if accel_deg_s2 is not None:
        positive("--accel", accel_deg_s2)
    if not isinstance(shorten, bool):
        raise InputError(f"--shorten: must be true or false, got {shorten!r}")
    return {"tolerance_deg": float(tol), "shorten": shorten, "accel_deg_s2": accel_deg_s2}


def check_spec(spec) -> None:
    """Validate a trajectory batch: no assignment settings, known export settings."""
    if spec.assign:
        raise InputError("assign: assignment settings given to a field batch")
    extra = sorted(set(spec.export) - set(EXPORT_DEFAULTS))
    if extra:
        raise InputError(f"export: unknown setting {extra[0]!r}")
    export_settings(**{**EXPORT_DEFAULTS, **spec.export})


def export_row(report: dict) -> dict:
    """The :data:`EXPORT_COLUMNS` of one field from its export report."""
    pj = report["points_per_joint"]

    def num(key):
        v = report.get(key)
        return float("nan") if v is None or not math.isfinite(v) else float(v)

    return {
        "executed_motion_s": num("motion_time_s"),
        "lower_bound_s": num("lower_bound_s"),
        "executed_ratio": num("ratio"),
        "raw_ratio": num("raw_ratio"),
        "export_wall_s": num("export_wall_s"),
        "points_per_joint": float(pj.get("median", float("nan"))),
        "points_per_joint_max": int(pj.get("max", 0)),
        "export_verified": bool(report["verified"] and report["within_speed_limits"]),
        "export_min_clearance": num("min_clearance_mm"),
    }


def solve_trajectories(model, spec, job, config) -> FieldRecord:
    """Plan the job's field, export and verify its trajectories (the worker of this kind)."""
    from astrobot_mnf.trajectories import build_trajectories

    res = plan_job(model, spec, job, config)
    rec = record_from_result(res, job, spec.keep_paths)
    ex = {**EXPORT_DEFAULTS, **spec.export}
    traj = build_trajectories(
        res,
        model,
        tolerance_deg=ex["tolerance_deg"],
        shorten_motion=ex["shorten"],
        accel_deg_s2=ex["accel_deg_s2"],
    )
    rec.summary.update(export_row(traj.report))
    return rec


KIND = register(
    JobKind(
        name="trajectory",
        check=check_spec,
        solve=solve_trajectories,
        columns=(*SUMMARY_COLUMNS, *EXPORT_COLUMNS),
        report="astrobot_mnf.viz.report_motion",
    )
)
