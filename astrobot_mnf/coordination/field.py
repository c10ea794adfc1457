"""Plan one field: directions, re-planning, verification, and the per-robot report.

- **reverse** (default): descend from the targets to the fold, drop the targets of
  robots that could not fold (they then wait folded, and so do neighbours whose
  targets their folded arms overlap) and plan again until every kept robot folds,
  and play that plan backwards. Every robot starts folded and the robots that were kept end
  exactly on their targets.
- **forward**: descend from the fold to the targets; robots that stall stay where
  they stopped.

Whatever the direction, the trajectory is verified with the collision engine
(``verify``) before it is reported.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.guarded import descend
from astrobot_mnf.targets import Assignment, assign_targets, random_targets

#: How many nearest neighbours are logged as blocking a failed robot.
N_BLOCKING = 3


@dataclass
class FieldResult:
    """Trajectories and per-robot status of one planned field.

    Attributes
    ----------
    robot_ids : ndarray of int, shape (N,)
    has_target : ndarray of bool, shape (N,)
        The robot had a usable target.
    target_angles : ndarray, shape (N, 2)
        Targets (rad); fold rows for robots without one.
    reached : ndarray of bool, shape (N,)
        The robot ends exactly on its target.
    convergence_step : ndarray of int, shape (N,)
        Step after which the robot no longer moves, for reached robots; -1 otherwise.
    failure : ndarray of str, shape (N,)
        ``""`` (reached or no target), ``"deadlock"`` (stalled, target given up),
        ``"displaced"`` (its target overlaps the fold of a robot that had to give up
        its own target and waits folded).
    blocking : ndarray of int, shape (N, 3)
        Ids of the nearest neighbours (smallest clearance) of each failed robot where
        it stalled, -1 padded.
    paths : ndarray, shape (T+1, N, 2)
        Joint angles of every robot at every step (rad), starting at the fold.
    steps, motion_time_s, wall_s : int, float, float
    collisions : int
        Collisions found by ``verify`` (must be 0).
    verification : dict
        ``VerifyReport.to_dict()``.
    strategy : dict
        What the planner did: replanning rounds, escapes, guard fallbacks.
    rejected : list of dict
        The target validation problems.
    """

    robot_ids: np.ndarray
    has_target: np.ndarray
    target_angles: np.ndarray
    reached: np.ndarray
    convergence_step: np.ndarray
    failure: np.ndarray
    blocking: np.ndarray
    paths: np.ndarray
    steps: int
    motion_time_s: float
    wall_s: float
    collisions: int
    verification: dict = field(default_factory=dict)
    strategy: dict = field(default_factory=dict)
    rejected: list = field(default_factory=list)

    @property
    def completeness(self) -> float:
        """Fraction of robots with a usable target that reach it (1.0 without targets)."""
        n = int(self.has_target.sum())
        return float(self.reached.sum()) / n if n else 1.0

    def to_summary(self) -> dict:
        """JSON-ready summary (the ``--json`` output of the run command)."""
        failed = np.flatnonzero(self.has_target & ~self.reached)
        return {
            "robots": int(len(self.robot_ids)),
            "targets": int(self.has_target.sum()),
            "completeness": self.completeness,
            "reached": int(self.reached.sum()),
            "deadlocked": [int(self.robot_ids[i]) for i in failed],
            "failures": {
                str(int(self.robot_ids[i])): {
                    "reason": str(self.failure[i]),
                    "blocking": [int(b) for b in self.blocking[i] if b >= 0],
                }
                for i in failed
            },
            "rejected_targets": self.rejected,
            "collisions": int(self.collisions),
            "steps": int(self.steps),
            "motion_time_s": float(self.motion_time_s),
            "wall_s": float(self.wall_s),
            "strategy": self.strategy,
        }


def _blocking(model: CollisionModel, q: np.ndarray, robots: np.ndarray) -> np.ndarray:
    out = np.full((model.n_robots, N_BLOCKING), -1, dtype=np.int64)
    if not robots.size:
        return out
    c = model.clearances(q, gradients=False)
    ids = model.arrays.ids
    for i in robots:  # failed robots only: a handful, once per field
        rows = np.flatnonzero((model.rr_pairs == i).any(axis=1))
        other = np.where(
            model.rr_pairs[rows, 0] == i, model.rr_pairs[rows, 1], model.rr_pairs[rows, 0]
        )
        order = np.argsort(c.rr[rows], kind="stable")[:N_BLOCKING]
        out[i, : order.size] = ids[other[order]]
    return out


#: Other settings a descent is tried again with when robots deadlock, in this order
#: (measured on the 9 incomplete fields of a 200-field sdss-v-like batch, see
#: docs/method-astrobots.md): beta folds first; weaker repulsion; more escapes.
RETRY_VARIANTS = ({"beta_weight": 3.0}, {"lambda2": 3.0}, {"max_escapes": 12})


def _descend_with_retries(model, q0, goals, active, config: RunConfig, rng):
    """``descend``, tried again with :data:`RETRY_VARIANTS` while robots deadlock.

    Returns the descent with the fewest deadlocked robots (the first on ties) and
    the number of extra descents run.
    """
    best = descend(model, q0, goals, active, config, rng)
    tries = 0
    for variant in RETRY_VARIANTS[: config.retries]:
        if not best.deadlocked.any():
            break
        tries += 1
        alt = descend(model, q0, goals, active, dataclasses.replace(config, **variant), rng)
        if alt.deadlocked.sum() < best.deadlocked.sum():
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
        c = model.clearances(q, gradients=False)
        bad = model.rr_pairs[c.rr < 0]
        pairs = bad[keep[bad[:, 0]] != keep[bad[:, 1]]]
        if not len(pairs):
            return keep
        victims = np.where(keep[pairs[:, 0]], pairs[:, 0], pairs[:, 1])
        keep[victims] = False
        failure[victims] = "displaced"


def _convergence(path: np.ndarray, reached: np.ndarray) -> np.ndarray:
    moved = np.any(path != path[-1], axis=2)  # (T+1, N): not yet at the final angles
    last = np.where(moved.any(axis=0), moved.shape[0] - 1 - np.argmax(moved[::-1], axis=0), -1)
    return np.where(reached, last + 1, -1)


def plan_field(
    model: CollisionModel, assignment: Assignment, config: RunConfig, verify_result: bool = True
) -> FieldResult:
    """Plan collision-free moves from the fold to the targets of ``assignment``.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout (its buffer is the one planned with).
    assignment : Assignment
        Usable targets (``assign_targets``).
    config : RunConfig
    verify_result : bool
        Verify the trajectory with the collision engine (always on in the CLI).

    Returns
    -------
    FieldResult
    """
    t0 = time.perf_counter()
    arr = model.arrays
    rng = np.random.default_rng(config.seed)
    fold = arr.parked.copy()
    has = assignment.has_target.copy()
    targets = assignment.angles
    failure = np.full(model.n_robots, "", dtype=object)
    escapes = retries = 0
    rounds = 0
    if config.direction == "reverse":
        keep = has.copy()
        stalled = np.zeros_like(fold)
        while True:  # ends: every round that does not succeed drops a robot
            rounds += 1
            keep = _drop_displaced(model, targets, fold, keep, failure)
            q0 = np.where(keep[:, None], targets, fold)
            res, tries = _descend_with_retries(model, q0, fold, keep, config, rng)
            retries += tries
            escapes += int(res.escapes.sum())
            if not res.deadlocked.any():
                break
            stalled[res.deadlocked] = res.path[-1][res.deadlocked]
            failure[res.deadlocked] = "deadlock"
            keep &= ~res.deadlocked
        path = res.path[::-1].copy()
        reached = keep & res.reached
        fallbacks = res.fallbacks
    else:
        res, retries = _descend_with_retries(model, fold, targets, has, config, rng)
        path, reached, fallbacks = res.path, has & res.reached, res.fallbacks
        escapes, rounds = int(res.escapes.sum()), 1
        failure[has & ~reached] = "deadlock"
    failed = np.flatnonzero(has & ~reached)
    if config.direction == "reverse":
        # where the failed robots stalled, with the others at their targets or folds
        q_block = np.where(reached[:, None], targets, fold)
        q_block[failure == "deadlock"] = stalled[failure == "deadlock"]
    else:
        q_block = path[-1]
    blocking = _blocking(model, q_block, failed)
    report = verify(model, path).to_dict() if verify_result else {}
    return FieldResult(
        robot_ids=arr.ids.copy(),
        has_target=has,
        target_angles=targets.copy(),
        reached=reached,
        convergence_step=_convergence(path, reached),
        failure=np.array(failure, dtype=str),
        blocking=blocking,
        paths=path,
        steps=len(path) - 1,
        motion_time_s=(len(path) - 1) * config.dt,
        wall_s=time.perf_counter() - t0,
        collisions=int(report.get("n_collisions", 0)),
        verification=report,
        strategy={
            "direction": config.direction,
            "method": config.method,
            "rounds": rounds,
            "retries": retries,
            "escapes": escapes,
            "guard_levels": [int(v) for v in fallbacks],
        },
        rejected=[p.to_dict() for p in assignment.problems],
    )


def run_random_field(model: CollisionModel, seed: int, config: RunConfig) -> FieldResult:
    """Plan a random collision-free field drawn with ``seed`` (see ``random_targets``)."""
    assignment = assign_targets(model, random_targets(model, seed))
    return plan_field(model, assignment, config)


def plan_transition(
    model: CollisionModel, start: Assignment, goal: Assignment, config: RunConfig
) -> FieldResult:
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
    conv = np.where(leg_b.reached, leg_b.convergence_step + offset, -1)
    strategy = {
        "legs": [leg_a.strategy, leg_b.strategy],
        "start_reached": int(leg_a.reached.sum()),
        "start_targets": int(leg_a.has_target.sum()),
    }
    return FieldResult(
        robot_ids=leg_b.robot_ids,
        has_target=leg_b.has_target,
        target_angles=leg_b.target_angles,
        reached=leg_b.reached,
        convergence_step=conv,
        failure=leg_b.failure,
        blocking=leg_b.blocking,
        paths=path,
        steps=len(path) - 1,
        motion_time_s=(len(path) - 1) * config.dt,
        wall_s=time.perf_counter() - t0,
        collisions=int(report["n_collisions"]),
        verification=report,
        strategy=strategy,
        rejected=leg_b.rejected,
    )
