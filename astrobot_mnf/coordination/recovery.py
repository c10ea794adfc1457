"""Recovery from stalled robots: re-plan from the middle of an executed plan.

A fault stops the motion at time ``t``: every robot stands at its planned angles of
that time (:func:`configuration_at`) and some robots never move again. The stalled
robots are modelled exactly like a layout's offline robots (``Robot.offline`` at
``offline_angles``, :func:`stall_robots`): the collision model parks them there, the
guard treats them as obstacles, target assignment rejects their own targets
(``offline_robot``) and targets their arms now cover (``collides_robot``). The rest
is planned from the configuration at ``t`` by the direct planner
(:func:`~astrobot_mnf.coordination.reconfigure.plan_direct`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.outcome import FieldOutcome
from astrobot_mnf.coordination.reconfigure import plan_direct
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout.model import Layout
from astrobot_mnf.targets import Targets, assign_targets


def configuration_at(outcome: FieldOutcome, at_time: float | None) -> np.ndarray:
    """Angles (rad, ``(N, 2)``) of every robot at ``at_time`` s of ``outcome``'s motion.

    Between two steps the robots move linearly in joint space (what ``verify``
    certifies), so the configuration is interpolated; ``None`` means the end.

    Raises
    ------
    InputError
        A time that is not finite, negative or beyond the plan's motion time, or an
        outcome with an irregular clock.
    """
    if outcome.clock is not None:
        raise InputError("start-from: the plan has an irregular clock (not an astrobot plan)")
    end = outcome.motion_time_s
    if at_time is None:
        return np.array(outcome.paths[-1], dtype=float)
    t = float(at_time)
    if not math.isfinite(t) or t < 0 or t > end + 1e-9:
        raise InputError(f"at-time: must lie within the plan's motion, 0 .. {end:g} s, got {t!r}")
    if not outcome.steps:
        return np.array(outcome.paths[0], dtype=float)
    s = min(t / outcome.dt, float(outcome.steps))
    k = min(int(s), outcome.steps - 1)
    f = s - k
    p0, p1 = outcome.paths[k], outcome.paths[k + 1]
    return np.where(f == 0.0, p0, p0 + f * (p1 - p0))


def robot_indices(layout: Layout, robot_ids) -> np.ndarray:
    """Indices of ``robot_ids`` in ``layout``; an unknown id is an :class:`InputError`."""
    out = []
    for rid in robot_ids:
        if not layout.has_robot(int(rid)):
            raise InputError(f"stalled: no robot {int(rid)} in layout {layout.name or '?'}")
        out.append(layout.index_of(int(rid)))
    return np.array(sorted(set(out)), dtype=np.intp)


def stall_robots(layout: Layout, q: np.ndarray, robot_ids) -> Layout:
    """The layout with robots ``robot_ids`` offline at their angles in ``q`` (rad)."""
    idx = set(robot_indices(layout, robot_ids).tolist())
    robots = []
    for k, r in enumerate(layout.robots):
        if k in idx:
            # clipped into the limits: file paths are float32 degrees
            a = min(max(float(q[k, 0]), r.alpha_limits[0]), r.alpha_limits[1])
            b = min(max(float(q[k, 1]), r.beta_limits[0]), r.beta_limits[1])
            r = dataclasses.replace(r, offline=True, offline_angles=(a, b))
        robots.append(r)
    return dataclasses.replace(layout, robots=tuple(robots))


def outcome_targets(outcome: FieldOutcome) -> Targets:
    """The targets of ``outcome`` as joint-angle targets (its robots with a target)."""
    has = np.asarray(outcome.has_target, bool)
    ang = np.asarray(outcome.target_angles, float)[has]
    return Targets(
        robot_ids=np.asarray(outcome.robot_ids)[has].astype(np.int64),
        xy=np.full(ang.shape, np.nan),
        angles=ang,
    )


def plan_recovery(
    outcome: FieldOutcome,
    stalled,
    at_time: float | None = None,
    targets: Targets | None = None,
    config: RunConfig | None = None,
) -> FieldOutcome:
    """Re-plan ``outcome`` from its configuration at ``at_time`` with robots stalled.

    Parameters
    ----------
    outcome : FieldOutcome
        The executed plan (``load_result`` of a result file, or ``plan``'s result).
    stalled : iterable of int
        Ids of the robots that stopped at ``at_time`` and never move again.
    at_time : float, optional
        Seconds into the plan's motion; default its end.
    targets : Targets, optional
        Where to go; default the targets of ``outcome``.
    config : RunConfig, optional
        Settings; default the configuration ``outcome`` was planned with.

    Returns
    -------
    FieldOutcome
        Planned on the layout with the stalled robots offline (``result.layout``);
        ``strategy`` adds ``stalled`` (ids), ``at_time_s`` and ``targets_before``.
    """
    layout = outcome.planned_layout()
    config = config or outcome.config or RunConfig()
    q = configuration_at(outcome, at_time)
    stalled_ids = [int(layout.arrays.ids[i]) for i in robot_indices(layout, stalled)]
    model = CollisionModel(stall_robots(layout, q, stalled_ids), buffer=config.buffer_mm)
    goal = assign_targets(model, targets if targets is not None else outcome_targets(outcome))
    result = plan_direct(model, q, goal, config)
    t = outcome.motion_time_s if at_time is None else float(at_time)
    result.strategy.update(
        {
            "stalled": stalled_ids,
            "at_time_s": t,
            "targets_before": int(np.count_nonzero(outcome.has_target)),
        }
    )
    return result
