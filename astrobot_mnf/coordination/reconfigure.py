"""Direct reconfiguration: from any collision-free configuration to a field's targets.

The field planner (``field.py``) knows one way home: the fold. Between two fields it
goes A -> fold -> B (:func:`~astrobot_mnf.coordination.field.plan_transition`), so
every robot travels both alpha arcs ``alpha_A -> 0`` and ``0 -> alpha_B`` and the
second leg waits for the slowest robot of the first.

:func:`plan_direct` goes through a *waypoint* instead: each robot folds its beta arm
*in line* (alpha turning back as beta folds, :func:`waypoints`), then unfolds onto B.
A beta-folded robot is compact, so the waypoint configuration is nearly always
collision-free and both legs are easy descents:

1. start -> waypoints, a forward guarded descent (folding in line seldom deadlocks);
2. waypoints -> targets, planned like a field from the fold (``plan_field`` with
   ``rest`` = the end of leg 1, so in reverse by default: targets -> waypoints,
   played backwards) -- robots end exactly on their targets;
3. both legs are re-timed where the robots' sum of the two is largest, and leg 2
   starts during leg 1, at the earliest offset whose whole path verifies; then the
   latest robots are *bridged* past their waypoints where that ends the plan sooner
   (``direct_timing``).

Robots whose waypoint collides (an obstacle, the boundary, a neighbour) take their
fold as waypoint. A first round (``fast``) moves the waypoint alphas of the slowest
robots toward their least travel (:func:`within_budget`); the in-line round is always
planned too. If the fast round misses robots, it is planned again with those in line
with their goal, the robots the in-line round missed (if any) with waypoints in line
with the goal only; then repair rounds keep the fast waypoints and fold only the
robots the fast round missed or stalled in leg 1 (then their neighbours too); then,
if no in-line round reached every robot, the in-line round's missed take the fold;
last, every robot goes through the fold (the A -> fold -> B route from this start,
leg 1 a forward descent). Of the rounds reaching most robots the fastest is kept. If
none reaches every robot, the first reaching most is planned again with its leg-1
stalled robots rescued and the residual-cluster stage in leg 2 (``direct_repair``),
and robots whose start is proven boxed in away from their goal are reported
``unreachable``. A plain descent straight from A to B was measured first and left: a
third of the robots of an sdss-v-like field deadlock (docs/reconfiguration.md).
"""

from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from astrobot_mnf import seeds
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.pairs import robots_in_collision
from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.direct_repair import boxed_in_starts, near, rescue_leg1
from astrobot_mnf.coordination.direct_timing import bridge, overlap, retime_legs, travel_through
from astrobot_mnf.coordination.field import descend_with_retries, plan_field
from astrobot_mnf.coordination.guarded import last_move_step
from astrobot_mnf.coordination.outcome import Failure, FieldOutcome
from astrobot_mnf.coordination.planner import Problem, check_agents
from astrobot_mnf.errors import InputError
from astrobot_mnf.kinematics import within_limits
from astrobot_mnf.targets import Assignment

log = logging.getLogger("astrobot_mnf")

#: Waypoint kinds per round (:func:`_rounds`): fast (the slowest robots' alphas moved,
#: :func:`within_budget`), in line (the beta arm folds back along itself), fast with the
#: robots the fast round missed in line with their goal; for the robots the in-line
#: round missed, in line with the goal only; fast with the robots the fast round missed
#: or that deadlocked in its leg 1 folded, then with their neighbours folded too (these
#: two with the shortest fold, :func:`_shortest_fold`); for the robots the in-line round
#: missed, the fold; the neighbours' repair round with the fold at alpha 0; then the
#: fold for every robot (the A -> fold -> B route).
ROUNDS = (
    "fast",
    "in-line",
    "fast-goal-in-line-missed",
    "goal-in-line-missed",
    "fast-fold-missed",
    "fast-fold-near-missed",
    "fold-missed",
    "fast-fold0-near-missed",
    "fold-all",
)
#: Budget slack of the fast rounds' waypoints (:func:`within_budget`).
FAST_SLACK = 0.15


def waypoints(
    model: CollisionModel,
    start: np.ndarray,
    goal: Assignment,
    fold: np.ndarray,
    goal_only: np.ndarray | bool = False,
    slack: float | None = None,
    turn_fold: bool = False,
) -> np.ndarray:
    """The waypoint of every robot: beta folded, alpha where both legs fold *in line*.

    A beta arm that folds while alpha turns back by the same angle keeps its world
    direction and slides back along itself: it sweeps almost nothing, and a descent
    to such waypoints seldom deadlocks (turning alpha the other way, or not at all,
    sweeps the arm across its neighbours). The waypoint's alpha is the smaller of
    the in-line alphas of the start and of the goal (``alpha + beta - beta_fold``),
    clipped to the alpha limits, so that both legs fold in line or better.

    With ``slack`` (the fast round) the alphas of the robots whose travel through
    their waypoint exceeds the budget are moved toward their least travel
    (:func:`within_budget`).

    A robot already on its target stays there. Robots flagged in ``fold`` (boolean
    ``(N,)``), robots without a target, offline
    robots and robots whose waypoint collides with anything take their fold (parked)
    angles (with ``turn_fold``, alpha a full turn on where that is shorter,
    :func:`_shortest_fold`); the layout check guarantees the all-folded configuration
    is free, so the loop ends.
    """
    arr = model.arrays
    parked = arr.parked
    beta = parked[:, 1]
    sums = goal.angles.sum(axis=1)
    inline = np.where(goal_only, sums, np.minimum(start.sum(axis=1), sums)) - beta
    alpha = np.clip(inline, arr.alpha_limits[:, 0], arr.alpha_limits[:, 1])
    if slack is not None:  # robots in line with their goal only keep that alpha
        fast = within_budget(alpha, start, goal.angles, beta, arr.alpha_limits, slack)
        alpha = np.where(goal_only, alpha, fast)
    mid = np.stack([alpha, beta], axis=1)
    # a robot already on its target waits there unless it is in the way
    at_goal = goal.has_target & np.all(start == goal.angles, axis=1)
    mid[at_goal] = start[at_goal]
    use_fold = np.asarray(fold, bool) | ~goal.has_target | ~model.online
    if turn_fold:
        parked = _shortest_fold(parked, start, goal.angles, arr.alpha_limits[:, 1])
    while True:
        w = np.where(use_fold[:, None], parked, mid)
        bad = robots_in_collision(model, w) & ~use_fold
        if not bad.any():
            return w
        use_fold |= bad


def _shortest_fold(parked, start, goal, hi):
    """The fold, its alpha turned by a full turn where the alpha range allows it and the
    robot's travel through it (:func:`_own_time`) is shorter: the same pose, so as free
    as the fold, but a robot from alpha 300 deg to 330 deg need not swing through 0."""
    turned = parked[:, 0] + 2.0 * np.pi
    own = _own_time(parked[:, 0], start, goal, parked[:, 1])
    shorter = (turned <= hi) & (_own_time(turned, start, goal, parked[:, 1]) < own)
    return np.stack([np.where(shorter, turned, parked[:, 0]), parked[:, 1]], axis=1)


def _own_time(alpha, start, goal, beta):
    """Each robot's travel through the waypoint ``(alpha, beta)``
    (:func:`~astrobot_mnf.coordination.direct_timing.travel_through`)."""
    return travel_through(start, np.stack([alpha, beta], axis=1), goal)


def _fastest(start, goal, beta, lo, hi):
    """Per robot the waypoint alpha in ``[lo, hi]`` of least travel, and that travel.

    The travel (:func:`_own_time`) is convex and piecewise linear in alpha: its least
    value on an interval is at a breakpoint or an end.
    """
    b1, b2 = np.abs(start[:, 1] - beta), np.abs(goal[:, 1] - beta)
    a1, a2 = start[:, 0], goal[:, 0]
    cand = np.stack([a1 - b1, a1 + b1, a2 - b2, a2 + b2, a1, a2, lo, hi], axis=1)
    cand = np.clip(cand, lo[:, None], hi[:, None])
    own = np.stack([_own_time(c, start, goal, beta) for c in cand.T], axis=1)
    k = np.argmin(own, axis=1)
    rows = np.arange(len(k))
    return cand[rows, k], own[rows, k]


def within_budget(alpha, start, goal, beta, limits, slack: float = 0.0) -> np.ndarray:
    """Move each waypoint alpha from ``alpha`` toward its fastest one just far enough
    that no robot's travel through its waypoint exceeds the budget.

    The budget is the slowest robot's least travel through any waypoint alpha (times
    ``1 + slack``): robots within it keep ``alpha`` (in line). The motion time of a
    direct plan is about the slowest robot's travel through its waypoint, and the in-line
    alpha, clipped at the alpha limits, can make a robot swing alpha the long way (from
    59 deg to 0 and on to 358 deg). Capping the moved alphas so that leg 2 stays in
    line (or leg 1) was tried too: on the measured pairs it changed nothing, the clipped
    in-line alpha leaving no room (docs/reconfiguration.md).
    """
    lo, hi = limits[:, 0], limits[:, 1]
    best, own = _fastest(start, goal, beta, lo, hi)
    budget = own.max(initial=0.0) * (1.0 + slack)
    frac = np.linspace(0.0, 1.0, 65)
    trial = alpha[:, None] + frac[None, :] * (best - alpha)[:, None]
    t = np.stack([_own_time(c, start, goal, beta) for c in trial.T], axis=1)
    ok = t <= budget + 1e-12
    ok[:, -1] = True  # the fastest alpha is within the budget by construction
    return trial[np.arange(len(alpha)), np.argmax(ok, axis=1)]


def _check_start(model: CollisionModel, start) -> np.ndarray:
    problem = Problem(start, start)  # shape and finiteness, the planners' own checks
    check_agents(problem, model.n_robots)
    q = model.prepare(problem.start)
    arr = model.arrays
    out = ~within_limits(arr, q)
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise InputError(f"start: robot {int(arr.ids[i])} is outside its joint limits")
    hit = robots_in_collision(model, q)
    if hit.any():
        ids = ", ".join(str(int(r)) for r in arr.ids[hit][:10])
        raise InputError(f"start: the start configuration collides (robots {ids})")
    return np.array(q, dtype=float)


def _one_round(model, start, goal, config, fold_mask, goal_only, rng, slack=None, turn=False):
    """Leg 1 (start -> waypoints) and leg 2 (waypoints -> targets) of one round.

    Leg 2 is planned without the residual-cluster stage: the next round is usually
    faster than the stage's appended phase (:func:`plan_direct` runs it last).
    """
    w = waypoints(model, start, goal, fold_mask, goal_only, slack, turn)
    leg1, _ = descend_with_retries(model, start, w, model.online.copy(), config, rng)
    q1 = leg1.paths[-1]
    no_local = dataclasses.replace(config, local_samples=0)
    leg2 = plan_field(model, goal, no_local, verify_result=False, rest=q1)
    return leg1, leg2, w


def _rounds(model, q0, goal: Assignment, config: RunConfig) -> list:
    """Plan the rounds of :data:`ROUNDS` until a fast-waypoint round reaches every robot.

    ``fast`` and ``in-line`` always; then the fast waypoints with the robots the fast
    round missed in line with their goal; then, from the robots the in-line round
    missed, goal-in-line; the fast waypoints with the robots the fast round missed or
    stalled in leg 1 folded, then with their neighbours folded too (the shortest fold).
    Only if no in-line round reached every robot: fold for the robots the in-line
    round missed; the neighbours' round with the fold at alpha 0; fold for all. Each
    entry is ``(robots reached, round index, leg 1, leg 2, waypoints)``.
    """
    rng = seeds.field_stream(config.seed, seeds.PLANNER)
    tried: list = []

    def run(k, fold_mask, goal_only):
        log.info("direct round %d (%s)", k + 1, ROUNDS[k])
        fast = ROUNDS[k].startswith("fast")
        # the fast rounds draw their own streams: the others plan as they did alone
        own = seeds.field_stream(seeds.field_seed(config.seed, k + 1), seeds.PLANNER)
        slack = FAST_SLACK if fast else None
        turn = ROUNDS[k] in ("fast-fold-missed", "fast-fold-near-missed")
        leg1, leg2, w = _one_round(
            model, q0, goal, config, fold_mask, goal_only, own if fast else rng, slack, turn
        )
        tried.append((int((leg2.reached & leg2.has_target).sum()), k, leg1, leg2, w))
        return leg2.has_target & ~leg2.reached

    none = np.zeros(model.n_robots, bool)
    fast_missed = run(0, none, none)
    missed = run(1, none, none)
    # a complete in-line round does not end the search: the rounds keeping the fast
    # waypoints are usually faster (the rounds that fold robots are not)
    if not fast_missed.any() or not run(2, none, fast_missed).any():
        return tried
    goal_only = missed
    if missed.any():
        missed = run(3, none, goal_only)
    # the fast waypoints for all but the robots the fast round missed or stalled in
    # its leg 1, then their neighbours too: the other robots keep their fast travel
    stuck = fast_missed.copy()
    stuck[tried[0][2].failed] = True
    around = near(model, stuck)
    if run(4, stuck, none).any() and run(5, around, none).any() and missed.any():
        if run(6, missed, goal_only).any() and run(7, around, none).any():
            run(8, np.ones(model.n_robots, bool), goal_only)
    return tried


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
        the ``round`` kept (:data:`ROUNDS`), ``waypoints_folded``, the legs' lengths,
        the offset at which leg 2 starts (``leg2_offset_steps``), the rounds
        ``tried`` (robots reached; motion time of those reaching the most) and, where
        a robot's start is proven trapped, ``start_boxed_in`` (id -> certificate).
    """
    t0 = time.perf_counter()
    q0 = _check_start(model, start)
    tried = _rounds(model, q0, goal, config)
    most = max(t[0] for t in tried)
    if most < goal.has_target.sum() and config.local_samples:
        # the residual-cluster stage on the first round reaching most (leg 2 re-planned
        # with it: plan_field seeds its own streams, so the descent is the same)
        _, k, leg1, _, w = next(t for t in tried if t[0] == most)
        if leg1.failed.size:
            leg1 = rescue_leg1(model, leg1, w, config)
        leg2 = plan_field(model, goal, config, verify_result=False, rest=leg1.paths[-1])
        tried.append((int((leg2.reached & leg2.has_target).sum()), k, leg1, leg2, w))
        most = max(most, tried[-1][0])
    best, notes = None, []
    for n, k, leg1, leg2, w in tried:
        notes.append({"round": ROUNDS[k], "reached": n, "motion_time_s": None})
        notes[-1]["local"] = "local" in leg2.strategy
        if n < most:
            continue
        out = _combine(model, q0, goal, config, leg1, leg2, w, k, verify_result, t0)
        notes[-1]["motion_time_s"] = out.motion_time_s
        if best is None or out.motion_time_s < best.motion_time_s:
            best = out
    trapped = boxed_in_starts(model, q0, goal, best.failed)
    if trapped:  # no plan can move these: say so, with the evidence
        rows = np.isin(model.arrays.ids, [int(r) for r in trapped])
        best.failure = np.where(rows, Failure.UNREACHABLE.value, best.failure)
        best.strategy["start_boxed_in"] = trapped
    best.wall_s = time.perf_counter() - t0
    best.strategy["tried"] = notes
    return best


def _combine(model, q0, goal, config, leg1, leg2, w, k, verify_result, t0) -> FieldOutcome:
    """One outcome of the two legs: re-timed, overlapped, bridged (``direct_timing``),
    verified."""
    leg1, leg2, timing = retime_legs(model, leg1, leg2, config.max_step_rad)
    tau, path, report = overlap(model, leg1, leg2, verify_result)
    bridged = bridge(model, leg1, leg2, tau, config.max_step_rad) if verify_result else None
    timing["bridged"] = bridged is not None
    if bridged is not None:
        tau, path, report = bridged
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
            "leg1_steps": leg1.steps,
            "leg1_deadlocked": int(leg1.failed.size),
            "leg2_offset_steps": tau,
            "timing": timing,
            "leg2": leg2.strategy,
        },
    )
