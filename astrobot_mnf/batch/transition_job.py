"""The transition kind of batch job: a pair of random fields, direct and via the fold.

``astrobot-mnf batch LAYOUT --transitions``: job seed ``S`` draws field A from
``seeds.field_seed(S, 0)`` and field B from ``seeds.field_seed(S, 1)``; the job plans
A -> B directly (:func:`~astrobot_mnf.coordination.reconfigure.plan_direct`, the
record's datasets and field columns) and A -> fold -> B
(:func:`~astrobot_mnf.coordination.plan_transition`, the ``via_*`` columns; its
completeness refers to B, ``via_start_completeness`` to A). Both start where the
instrument stands in field A (:func:`~astrobot_mnf.coordination.field_stance`).
"""

from __future__ import annotations

import dataclasses

from astrobot_mnf import seeds
from astrobot_mnf.batch.field_job import check_spec, record_from_result
from astrobot_mnf.batch.kinds import JobKind, register
from astrobot_mnf.store.batch_file import SUMMARY_COLUMNS, FieldRecord

#: The field columns (of the direct plan) and the comparison with the fold route.
TRANSITION_COLUMNS = (
    *SUMMARY_COLUMNS,
    ("via_completeness", "f8"),
    ("via_start_completeness", "f8"),
    ("via_motion_time_s", "f8"),
    ("via_collisions", "i8"),
    ("lower_bound_s", "f8"),
    ("time_ratio", "f8"),
    ("direct_round", "str"),
)


def start_completeness(via) -> float:
    """Fraction of field A's targeted robots that the A -> fold -> B plan starts on A.

    ``plan_transition`` plans fold -> A as a field and starts the robots it could not
    place on A where its plan left them (folded): where this is below 1 some robot's A
    target cannot be reached from the fold, and both plans start without it on A
    (the direct plan from :func:`~astrobot_mnf.coordination.field_stance` too).
    """
    n = via.strategy["start_targets"]
    return via.strategy["start_reached"] / n if n else 1.0


def solve_transition(model, spec, job, config) -> FieldRecord:
    """Plan the job's field pair both ways (the worker of this kind)."""
    from astrobot_mnf.coordination import field_stance, plan_transition
    from astrobot_mnf.coordination.reconfigure import plan_direct
    from astrobot_mnf.targets import assign_targets, random_targets
    from astrobot_mnf.trajectories.timing import lower_bound_s

    config = dataclasses.replace(config, seed=int(job.seed))
    a, b = (
        assign_targets(model, random_targets(model, seeds.field_seed(job.seed, k))) for k in (0, 1)
    )
    stand = field_stance(model, a, config)
    direct = plan_direct(model, stand, b, config)
    via = plan_transition(model, a, b, config)
    rec = record_from_result(direct, job, spec.keep_paths)
    vs = via.summary()
    rec.summary.update(
        {
            "via_completeness": vs["completeness"],
            "via_start_completeness": start_completeness(via),
            "via_motion_time_s": vs["motion_time_s"],
            "via_collisions": vs["collisions"],
            "lower_bound_s": lower_bound_s(stand, b.angles, config.speed_deg_s),
            "time_ratio": direct.motion_time_s / via.motion_time_s if via.steps else 1.0,
            "direct_round": direct.strategy["round"],
        }
    )
    return rec


KIND = register(
    JobKind(
        name="transition",
        check=check_spec,
        solve=solve_transition,
        columns=TRANSITION_COLUMNS,
        report="astrobot_mnf.viz.report_transition",
    )
)
