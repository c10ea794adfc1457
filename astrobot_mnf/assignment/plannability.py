"""Plan the chosen assignment; re-assign around robots that fail; repeat, bounded.

Round ``r`` plans the current choice with :func:`~astrobot_mnf.coordination.plan_field`.
When robots miss their targets, their candidates are forbidden and the assignment
is solved again with every robot farther than two neighbour hops from a failed
robot keeping its target (so the planned part of the field stays as it was), then
filled (:func:`~astrobot_mnf.assignment.greedy.fill_choice`). A displaced robot's
candidate is not forbidden: it failed because a neighbour waited folded, and the
fold rows of the solver already require that neighbour to get a target.
After ``max_rounds - 1`` re-assignments the choice shrinks to the robots that
reached their targets, which the last plan proves feasible, and is planned once
more to confirm.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from astrobot_mnf.assignment.greedy import fill_choice
from astrobot_mnf.assignment.ilp import Solution
from astrobot_mnf.assignment.output import to_targets
from astrobot_mnf.assignment.problem import Problem, violations
from astrobot_mnf.coordination.outcome import Failure

#: Planner failures whose candidate is forbidden in the next round.
FORBID = (Failure.DEADLOCK, Failure.ROUND_LIMIT, Failure.STEP_LIMIT)
DEFAULT_MAX_ROUNDS = 4


@dataclass
class PlanLoop:
    """What the plannability loop did.

    Attributes
    ----------
    choice : ndarray of int
        The final choice (every robot in it reached its target in ``outcome``).
    outcome : FieldOutcome or None
        The last plan.
    rounds : int
        Plans run.
    forbidden : ndarray of bool, shape (C,)
        Candidates given up.
    given_up : list of dict
        ``robot``, ``catalog_id``, ``weight``, ``round``, ``reason`` of every target
        the loop gave up.
    history : list of dict
        Per round: assigned, reached, failed, plan wall seconds.
    """

    choice: np.ndarray
    outcome: object
    rounds: int
    forbidden: np.ndarray
    given_up: list = field(default_factory=list)
    history: list = field(default_factory=list)


def plan_choice(problem: Problem, choice: np.ndarray, config):
    """Plan ``choice`` as an ordinary field; returns the planner's outcome."""
    from astrobot_mnf.coordination import plan_field
    from astrobot_mnf.targets import assign_targets

    asg = assign_targets(problem.model, to_targets(problem, choice))
    if asg.problems:  # the solver's constraints are the validator's: a bug if reached
        raise RuntimeError(f"assignment rejected by assign_targets: {asg.problems[:3]}")
    return plan_field(problem.model, asg, config)


def _ring(problem: Problem, robots: np.ndarray, hops: int = 2) -> np.ndarray:
    """Boolean ``(N,)``: within ``hops`` neighbour steps of ``robots``."""
    near = np.zeros(problem.n_robots, bool)
    near[robots] = True
    rr = problem.model.rr_pairs
    for _ in range(hops):
        grow = near.copy()
        grow[rr[near[rr[:, 0]], 1]] = True
        grow[rr[near[rr[:, 1]], 0]] = True
        near = grow
    return near


def plannable_assignment(
    problem: Problem,
    solve: Callable[..., Solution],
    first: Solution,
    config,
    max_rounds: int = DEFAULT_MAX_ROUNDS,
) -> PlanLoop:
    """Plan ``first``'s choice and re-assign around failures until the plan is complete.

    Parameters
    ----------
    problem : Problem
    solve : callable
        ``solve(forbidden=..., fixed=...) -> Solution`` (the ILP or greedy solver).
    first : Solution
        The initial assignment.
    config : RunConfig
        Planner settings.
    max_rounds : int
        Plans before the choice shrinks to what was reached (one more plan confirms).

    Returns
    -------
    PlanLoop
    """
    c = problem.cands
    ids = problem.model.arrays.ids
    forbidden = np.zeros(len(c), bool)
    choice = np.asarray(first.choice, dtype=np.intp)
    loop = PlanLoop(choice, None, 0, forbidden)
    shrunk = False
    while True:
        loop.rounds += 1
        t0 = time.perf_counter()
        out = plan_choice(problem, choice, config)
        reached_robot = np.asarray(out.reached, bool)
        ok = reached_robot[c.robot[choice]]
        loop.history.append(
            {
                "round": loop.rounds,
                "assigned": int(len(choice)),
                "reached": int(ok.sum()),
                "failed": {str(ids[c.robot[a]]): str(out.failure[c.robot[a]]) for a in choice[~ok]},
                "collisions": int(out.collisions),
                "plan_wall_s": time.perf_counter() - t0,
            }
        )
        loop.choice, loop.outcome = choice, out
        if ok.all() or shrunk:
            return loop
        failed = choice[~ok]
        reasons = np.asarray(out.failure)[c.robot[failed]]
        give = failed[np.isin(reasons, FORBID)] if np.isin(reasons, FORBID).any() else failed
        forbidden[give] = True
        for a in give.tolist():
            loop.given_up.append(
                {
                    "robot": int(ids[c.robot[a]]),
                    "catalog_id": str(problem.catalog.ids[c.target[a]]),
                    "weight": float(c.weight[a]),
                    "round": loop.rounds,
                    "reason": str(out.failure[c.robot[a]]),
                }
            )
        if loop.rounds >= max_rounds:
            choice, shrunk = _shrink(problem, choice[ok], loop, forbidden), True
            continue
        choice = _reassign(problem, solve, choice, failed, forbidden)


def _reassign(problem, solve, choice, failed, forbidden) -> np.ndarray:
    """Solve again with far-away robots fixed; fill; fall back to unfixed if infeasible."""
    c = problem.cands
    far = ~_ring(problem, c.robot[failed])[c.robot[choice]]
    fixed = choice[far & ~forbidden[choice]]
    sol = solve(forbidden=forbidden, fixed=fixed)
    if sol.status.startswith(("no_solution", "time_limit_no", "status_")):
        sol = solve(forbidden=forbidden, fixed=None)
    return fill_choice(problem, sol.choice, problem.usable & ~forbidden)


def _shrink(problem, reached_choice, loop: PlanLoop, forbidden) -> np.ndarray:
    """The reached robots only; drop any that would now touch an idle robot's fold."""
    choice = np.asarray(reached_choice, dtype=np.intp)
    while violations(problem, choice):
        busy = np.zeros(problem.n_robots, bool)
        busy[problem.cands.robot[choice]] = True
        fh = problem.fold_hits
        sel = np.isin(fh[:, 0], choice) & ~busy[fh[:, 1]]
        if not sel.any():
            break
        drop = np.unique(fh[sel, 0])
        forbidden[drop] = True
        c, ids = problem.cands, problem.model.arrays.ids
        for a in drop.tolist():
            loop.given_up.append(
                {
                    "robot": int(ids[c.robot[a]]),
                    "catalog_id": str(problem.catalog.ids[c.target[a]]),
                    "weight": float(c.weight[a]),
                    "round": loop.rounds,
                    "reason": "neighbour_given_up",
                }
            )
        choice = np.setdiff1d(choice, drop)
    return choice
