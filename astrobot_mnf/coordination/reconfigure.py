"""Direct reconfiguration: from any collision-free configuration to a field's targets.

The field planner (``field.py``) knows one way home: the fold. Between two fields it
goes A -> fold -> B (:func:`~astrobot_mnf.coordination.field.plan_transition`), so
every robot travels both alpha arcs ``alpha_A -> 0`` and ``0 -> alpha_B`` and the
second leg waits for the slowest robot of the first.

:func:`plan_direct` goes through a *waypoint* instead: each robot folds its beta arm
while its alpha turns half way from ``alpha_A`` to ``alpha_B`` (``(alpha_mid,
beta_fold)``), then unfolds onto B. A beta-folded robot is compact, so the waypoint
configuration is nearly always collision-free and both legs are easy descents:

1. start -> waypoints, a forward guarded descent (folding, which seldom deadlocks);
2. waypoints -> targets, planned like a field from the fold (``plan_field`` with
   ``rest`` = the end of leg 1, so in reverse by default: targets -> waypoints,
   played backwards) -- robots end exactly on their targets.

Robots whose waypoint collides at the start (an obstacle, the boundary, a neighbour)
take their fold as waypoint. Robots that miss their target are planned again with the
fold as waypoint (round 2), and if some still miss it every robot goes through the
fold (round 3: the A -> fold -> B route from this start); the round that reaches
most robots is kept (the earliest on ties). A plain descent straight from A to B was
measured first and left: a third of the robots of an sdss-v-like field deadlock
(docs/reconfiguration.md).
"""

from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from astrobot_mnf import seeds
from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.collision.pairs import robots_in_collision
from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.field import _descend_with_retries, plan_field
from astrobot_mnf.coordination.guarded import last_move_step
from astrobot_mnf.coordination.outcome import FieldOutcome
from astrobot_mnf.coordination.planner import _configuration
from astrobot_mnf.errors import InputError
from astrobot_mnf.targets import Assignment

log = logging.getLogger("astrobot_mnf")

#: Waypoint kinds per round: half way in alpha with beta folded, then the fold for the
#: robots that missed their targets, then the fold for every robot.
ROUNDS = ("midway", "fold-missed", "fold-all")


def lower_bound_s(start: np.ndarray, goal: np.ndarray, active: np.ndarray, config) -> float:
    """Least motion time of any plan: the largest joint travel of a robot / joint speed."""
    if not np.any(active):
        return 0.0
    travel = np.abs(np.asarray(goal, float) - np.asarray(start, float))[np.asarray(active)]
    return float(travel.max() / config.max_step_rad * config.dt)


def waypoints(
    model: CollisionModel, start: np.ndarray, goal: Assignment, fold: np.ndarray
) -> np.ndarray:
    """The waypoint of every robot: ``(alpha half way start -> goal, beta folded)``.

    Robots flagged in ``fold`` (boolean ``(N,)``), robots without a target and
    robots whose waypoint collides with anything take their fold (parked) angles;
    the layout check guarantees the all-folded configuration is free, so the loop
    ends.
    """
    parked = model.arrays.parked
    mid = np.stack([0.5 * (start[:, 0] + goal.angles[:, 0]), parked[:, 1]], axis=1)
    use_fold = np.asarray(fold, bool) | ~goal.has_target | ~model.online
    while True:
        w = np.where(use_fold[:, None], parked, mid)
        bad = robots_in_collision(model, w) & ~use_fold
        if not bad.any():
            return w
        use_fold |= bad


def _check_start(model: CollisionModel, start) -> np.ndarray:
    q = model.prepare(_configuration(start, "start", (model.n_robots, 2)))
    arr = model.arrays
    lim = arr.limits
    out = (q < lim[:, :, 0] - 1e-9) | (q > lim[:, :, 1] + 1e-9)
    if out.any():
        i = int(np.argwhere(out)[0, 0])
        raise InputError(f"start: robot {int(arr.ids[i])} is outside its joint limits")
    hit = robots_in_collision(model, q)
    if hit.any():
        ids = ", ".join(str(int(r)) for r in arr.ids[hit][:10])
        raise InputError(f"start: the start configuration collides (robots {ids})")
    return np.array(q, dtype=float)


def _one_round(model, start, goal, config, fold_mask, rng):
    """Leg 1 (start -> waypoints) and leg 2 (waypoints -> targets) of one round."""
    w = waypoints(model, start, goal, fold_mask)
    leg1, _ = _descend_with_retries(model, start, w, model.online.copy(), config, rng)
    q1 = leg1.paths[-1]
    leg2 = plan_field(model, goal, config, verify_result=False, rest=q1)
    return leg1, leg2, w


def plan_direct(
    model: CollisionModel,
    start,
    goal: Assignment,
    config: RunConfig,
    verify_result: bool = True,
) -> FieldOutcome:
    """Plan from the configuration ``start`` to the targets of ``goal`` without folding.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout (offline robots stand at their parked angles).
    start : array_like, shape (N, 2)
        Collision-free start configuration (rad), inside the joint limits.
    goal : Assignment
        The targets (``assign_targets``); robots without one end folded.
    config : RunConfig
        Settings; ``config.seed`` seeds the escapes.
    verify_result : bool
        Verify the trajectory with the collision engine.

    Returns
    -------
    FieldOutcome
        Status and failures refer to ``goal``; ``strategy`` holds ``route`` (``direct``),
        the ``round`` kept (:data:`ROUNDS`), ``waypoints_folded`` and ``lower_bound_s``.
    """
    t0 = time.perf_counter()
    q0 = _check_start(model, start)
    rng = seeds.field_stream(config.seed, seeds.PLANNER)
    fold_mask = np.zeros(model.n_robots, bool)
    best = None
    for k, kind in enumerate(ROUNDS):
        if kind == "fold-all":
            fold_mask[:] = True
        log.info("direct round %d (%s): %d waypoints folded", k + 1, kind, int(fold_mask.sum()))
        leg1, leg2, w = _one_round(model, q0, goal, config, fold_mask, rng)
        n = int((leg2.reached & leg2.has_target).sum())
        if best is None or n > best[0]:
            best = (n, k, leg1, leg2, w)
        missed = leg2.has_target & ~leg2.reached
        if not missed.any():
            break
        fold_mask |= missed
    _, k, leg1, leg2, w = best
    return _combine(model, q0, goal, config, leg1, leg2, w, k, verify_result, t0)


def _combine(model, q0, goal, config, leg1, leg2, w, k, verify_result, t0) -> FieldOutcome:
    """One outcome of the two legs: the path, its verification and the strategy."""
    path = np.concatenate([leg1.paths, leg2.paths[1:]])
    report = verify(model, path).to_dict() if verify_result else {}
    offset = len(leg1.paths) - 1
    reached = leg2.reached
    return dataclasses.replace(
        leg2,
        convergence_step=np.where(reached, last_move_step(path, reached), -1),
        paths=path,
        wall_s=time.perf_counter() - t0,
        collisions=int(report.get("n_collisions", 0)),
        verification=report,
        strategy={
            "route": "direct",
            "round": ROUNDS[k],
            "waypoints_folded": int(np.all(w == model.arrays.parked, axis=1).sum()),
            "leg1_steps": offset,
            "leg1_deadlocked": int(leg1.failed.size),
            "lower_bound_s": lower_bound_s(q0, goal.angles, model.online, config),
            "leg2": leg2.strategy,
        },
    )
