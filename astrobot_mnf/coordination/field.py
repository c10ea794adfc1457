"""Plan one field: directions, re-planning, verification, and the per-robot report.

- **reverse** (default): descend from the targets to the fold, drop the targets of
  robots that could not fold (they then wait folded, and so do neighbours whose
  targets their folded arms overlap) and plan again until every kept robot folds,
  and play that plan backwards. Every robot starts folded and the robots that were kept end
  exactly on their targets.
- **forward**: descend from the fold to the targets; robots that stall stay where
  they stopped.

In the reverse direction, robots still failed at the end go to the residual-cluster
stage (``local_cluster.py``): proven ``unreachable``, or planned home by a local
complete planner in an extra phase. Whatever the direction, the trajectory is
verified with the collision engine (``verify``) before it is reported.
"""

from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from astrobot_mnf import seeds
from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.collision.pairs import all_clearances
from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.guarded import GuardedDescent, last_move_step
from astrobot_mnf.coordination.local_cluster import needs_local, solve_residual
from astrobot_mnf.coordination.outcome import Failure, FieldOutcome
from astrobot_mnf.coordination.planner import Problem
from astrobot_mnf.targets import Assignment, assign_targets, random_targets

log = logging.getLogger("astrobot_mnf")

#: How many nearest neighbours are logged as blocking a failed robot.
N_BLOCKING = 3


def _blocking(model: CollisionModel, q: np.ndarray, robots: np.ndarray) -> np.ndarray:
    """Ids of the ``N_BLOCKING`` nearest neighbours (smallest clearance) of each robot listed.

    Vectorized over the failed robots' pairs: a field where every robot fails (a step
    limit of 2 on 30,000 robots) costs one sort, not a scan of all pairs per robot.
    """
    out = np.full((model.n_robots, N_BLOCKING), -1, dtype=np.int64)
    if not robots.size:
        return out
    c = all_clearances(model, q)
    failed = np.zeros(model.n_robots, bool)
    failed[robots] = True
    pr = model.rr_pairs
    # each pair once from each failed side: (robot, neighbour, clearance)
    sides = [(pr[:, 0], pr[:, 1]), (pr[:, 1], pr[:, 0])]
    me = np.concatenate([a[failed[a]] for a, _ in sides])
    other = np.concatenate([b[failed[a]] for a, b in sides])
    clear = np.concatenate([c.rr[failed[a]] for a, _ in sides])
    # stable: by robot, then clearance, then pair order (as a per-robot argsort gave)
    order = np.lexsort((clear, me))
    me, other = me[order], other[order]
    rank = np.arange(me.size) - np.searchsorted(me, me)
    keep = rank < N_BLOCKING
    out[me[keep], rank[keep]] = model.arrays.ids[other[keep]]
    return out


#: Other settings a descent is tried again with when robots deadlock, in this order
#: (measured on the 9 incomplete fields of a 200-field sdss-v-like batch, see
#: docs/method-astrobots.md): beta folds first; weaker repulsion; more escapes.
RETRY_VARIANTS = ({"beta_weight": 3.0}, {"mnf.lambda2": 3.0}, {"max_escapes": 12})


def descend_with_retries(model, q0, goals, active, config: RunConfig, rng):
    """:class:`GuardedDescent`, tried again with :data:`RETRY_VARIANTS` while robots deadlock.

    Returns the descent with the fewest deadlocked robots (the first on ties) and
    the number of extra descents run.
    """
    problem = Problem(q0, goals, active)
    best = GuardedDescent(model, config, rng).solve(problem)
    tries = 0
    for variant in RETRY_VARIANTS[: config.retries]:
        if not best.failed.size:
            break
        tries += 1
        alt = GuardedDescent(model, config.with_values(variant), rng).solve(problem)
        if alt.failed.size < best.failed.size:
            best = alt
    return best, tries


def _drop_displaced(
    model: CollisionModel,
    targets: np.ndarray,
    fold: np.ndarray,
    keep: np.ndarray,
    failure: np.ndarray,
) -> np.ndarray:
    """Drop kept robots whose target overlaps the fold of a robot that waits folded.

    A robot whose target was given up waits at its fold for the whole move; a
    neighbour's target that its folded arm touches can then not be reached either.
    """
    keep = keep.copy()
    while True:
        q = np.where(keep[:, None], targets, fold)
        c = all_clearances(model, q)
        bad = model.rr_pairs[c.rr < 0]
        pairs = bad[keep[bad[:, 0]] != keep[bad[:, 1]]]
        if not len(pairs):
            return keep
        victims = np.where(keep[pairs[:, 0]], pairs[:, 0], pairs[:, 1])
        keep[victims] = False
        failure[victims] = Failure.DISPLACED


def plan_field(
    model: CollisionModel,
    assignment: Assignment,
    config: RunConfig,
    verify_result: bool = True,
    rest: np.ndarray | None = None,
) -> FieldOutcome:
    """Plan collision-free moves from the fold to the targets of ``assignment``.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout (its buffer is the one planned with).
    assignment : Assignment
        Usable targets (``assign_targets``).
    config : RunConfig
        Settings; ``config.seed`` seeds the escape manoeuvres.
    verify_result : bool
        Verify the trajectory with the collision engine (always on in the CLI).
    rest : ndarray, shape (N, 2), optional
        Collision-free configuration (rad) the plan starts from and robots that miss
        their targets wait at, instead of the fold (``coordination.reconfigure``).

    Returns
    -------
    FieldOutcome
    """
    t0 = time.perf_counter()
    rng = seeds.field_stream(config.seed, seeds.PLANNER)
    plan = _plan_reverse if config.direction == "reverse" else _plan_forward
    if rest is None:
        rest = model.arrays.parked
    path, reached, failure, q_block, strategy = plan(model, assignment, config, rng, rest)
    has = assignment.has_target.copy()
    if config.direction == "reverse" and config.local_samples and needs_local(failure):
        path, reached, failure, local = solve_residual(
            model, assignment.angles, has, path, reached, failure, config
        )
        strategy["local"] = local.to_dict()
    failed = np.flatnonzero(has & ~reached)
    report = {}
    if verify_result:
        log.info("verifying %d steps of %d robots", len(path) - 1, model.n_robots)
        report = verify(model, path).to_dict()
    return FieldOutcome(
        robot_ids=model.arrays.ids.copy(),
        has_target=has,
        target_angles=assignment.angles.copy(),
        reached=reached,
        convergence_step=last_move_step(path, reached),
        failure=np.array(failure, dtype=str),
        blocking=_blocking(model, q_block, failed),
        paths=path,
        dt=config.dt,
        wall_s=time.perf_counter() - t0,
        collisions=int(report.get("n_collisions", 0)),
        method=config.method,
        verification=report,
        strategy={"direction": config.direction, "method": config.method, **strategy},
        rejected=[p.to_dict() for p in assignment.problems],
        layout=model.layout,
        config=config,
    )


def _plan_reverse(model: CollisionModel, assignment: Assignment, config: RunConfig, rng, rest):
    """Targets -> fold, re-planned without the robots that could not fold, played backwards.

    Every failed round drops at least one robot, and at most ``config.max_rounds``
    rounds run; if the last allowed round still leaves robots that cannot fold, every
    robot still in play waits folded (``round-limit``), which is always collision-free.
    """
    fold = np.array(rest, dtype=float)  # the fold, or another configuration to wait at
    targets = assignment.angles
    keep = assignment.has_target.copy()
    failure = np.full(model.n_robots, "", dtype=object)
    stalled = np.zeros_like(fold)
    escapes = retries = rounds = 0
    while True:
        rounds += 1
        keep = _drop_displaced(model, targets, fold, keep, failure)
        log.info("planning round %d: %d robots", rounds, int(keep.sum()))
        q0 = np.where(keep[:, None], targets, fold)
        res, tries = descend_with_retries(model, q0, fold, keep, config, rng)
        retries += tries
        escapes += res.strategy["escapes"]
        dead = res.failure == Failure.DEADLOCK
        if not dead.any():
            break
        stalled[dead] = res.paths[-1][dead]
        failure[dead] = Failure.DEADLOCK
        keep &= ~dead
        if rounds >= config.max_rounds:
            failure[keep] = Failure.ROUND_LIMIT
            keep[:] = False
            res = GuardedDescent(model, config, rng).solve(Problem(fold, fold, keep))  # all folded
            break
    reached = keep & res.reached
    # where the failed robots stalled, with the others at their targets or folds
    q_block = np.where(reached[:, None], targets, fold)
    q_block[failure == Failure.DEADLOCK] = stalled[failure == Failure.DEADLOCK]
    strategy = {
        "rounds": rounds,
        "retries": retries,
        "escapes": escapes,
        "guard_levels": res.strategy["guard_levels"],
    }
    # a reversed view, not a copy: one path array per field (desi-5000: 29 MB each)
    return res.paths[::-1], reached, failure, q_block, strategy


def _plan_forward(model: CollisionModel, assignment: Assignment, config: RunConfig, rng, rest):
    """Fold (or ``rest``) -> targets directly; robots that stall stay where they stopped."""
    has = assignment.has_target
    log.info("planning forward: %d robots", int(has.sum()))
    res, retries = descend_with_retries(
        model, np.array(rest, dtype=float), assignment.angles, has, config, rng
    )
    reached = has & res.reached
    failure = np.full(model.n_robots, "", dtype=object)
    failure[has & ~reached] = Failure.DEADLOCK
    strategy = {
        "rounds": 1,
        "retries": retries,
        "escapes": res.strategy["escapes"],
        "guard_levels": res.strategy["guard_levels"],
    }
    return res.paths, reached, failure, res.paths[-1], strategy


def run_random_field(model: CollisionModel, seed: int, config: RunConfig) -> FieldOutcome:
    """Plan the random field of ``seed``: the seed draws the targets and seeds the escapes.

    This is the one seed story of the toolkit: ``astrobot-mnf run LAYOUT --seed S`` and
    the batch field whose seed is S both call this function and give the same outcome.
    """
    assignment = assign_targets(model, random_targets(model, seed))
    return plan_field(model, assignment, dataclasses.replace(config, seed=int(seed)))


def plan_transition(
    model: CollisionModel, start: Assignment, goal: Assignment, config: RunConfig
) -> FieldOutcome:
    """Field to field: from the targets of ``start`` through the fold to those of ``goal``.

    Both legs are planned as fields from the fold (so in reverse by default); the
    first is played backwards (start -> fold) and followed by the second
    (fold -> goal). Robots that could not be placed on ``start`` stay folded during
    the first leg. Status, completeness and failures refer to ``goal``.
    """
    t0 = time.perf_counter()
    leg_a = plan_field(model, start, config, verify_result=False)
    leg_b = plan_field(model, goal, config, verify_result=False)
    path = np.concatenate([leg_a.paths[::-1], leg_b.paths[1:]])
    report = verify(model, path).to_dict()
    offset = len(leg_a.paths) - 1
    return dataclasses.replace(
        leg_b,
        convergence_step=np.where(leg_b.reached, leg_b.convergence_step + offset, -1),
        paths=path,
        wall_s=time.perf_counter() - t0,
        collisions=int(report["n_collisions"]),
        verification=report,
        strategy={
            "legs": [leg_a.strategy, leg_b.strategy],
            "start_reached": int(leg_a.reached.sum()),
            "start_targets": int(leg_a.has_target.sum()),
        },
    )


def field_stance(model: CollisionModel, assignment: Assignment, config: RunConfig) -> np.ndarray:
    """Where the robots stand in a field: the end of its plan from the fold, ``(N, 2)``.

    Every robot the plan brings home stands exactly on its target; one it cannot (a
    target boxed in by fixed obstacles, a knot) stands where the plan leaves it, as
    :func:`plan_transition` starts it. The start of a direct field-to-field plan
    that the instrument can actually be in.
    """
    return plan_field(model, assignment, config, verify_result=False).paths[-1].copy()
