"""From a catalog to a planned assignment: build, solve, plan, explain idle robots."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import numpy as np

from astrobot_mnf.assignment.catalog import Catalog
from astrobot_mnf.assignment.exact import solve_exact
from astrobot_mnf.assignment.greedy import _State, fill_choice, solve_greedy
from astrobot_mnf.assignment.ilp import Solution
from astrobot_mnf.assignment.output import assignment_records
from astrobot_mnf.assignment.plannability import DEFAULT_MAX_ROUNDS, PlanLoop, plannable_assignment
from astrobot_mnf.assignment.problem import DEFAULT_MARGIN_MM, Problem, build_problem
from astrobot_mnf.errors import InputError
from astrobot_mnf.validation import integer, positive

METHODS = ("ilp", "greedy")
#: Why a robot ends without a target, in the order they are tested.
IDLE_REASONS = {
    "offline": "the robot is offline",
    "no_reachable_target": "no catalog target lies within its reach and joint limits",
    "obstacles": "every reachable target makes it touch a fixed obstacle, an offline robot, "
    "the field boundary, or a folded neighbour that cannot move",
    "given_up": "its target was given up in the plannability loop",
    "targets_taken": "every target it can reach is observed by another robot",
    "all_conflicting": "each of its free targets collides with a chosen configuration "
    "or with the fold of an idle neighbour",
    "unexplained": "it could take a free, collision-free target (should not happen)",
}


@dataclass(frozen=True)
class AssignConfig:
    """Settings of :func:`assign_catalog`.

    Attributes
    ----------
    method : {"ilp", "greedy"}
    time_limit_s : float
        Time limit of each integer-program solve (s).
    max_rounds : int
        Plans of the plannability loop before the choice shrinks to what was reached.
    plan : bool
        Run the plannability loop (else the assignment is returned unplanned).
    margin_mm : float
        Clearance (mm) below which two shapes count as touching.
    """

    method: str = "ilp"
    time_limit_s: float = 10.0
    max_rounds: int = DEFAULT_MAX_ROUNDS
    plan: bool = True
    margin_mm: float = DEFAULT_MARGIN_MM

    def __post_init__(self):
        if self.method not in METHODS:
            raise InputError(f"method: expected one of {', '.join(METHODS)}, got {self.method!r}")
        positive("time_limit_s", self.time_limit_s)
        integer("max_rounds", self.max_rounds, 1)
        positive("margin_mm", self.margin_mm, strict=False)
        if not isinstance(self.plan, bool):
            raise InputError(f"plan: must be true or false, got {self.plan!r}")


@dataclass
class AssignResult:
    """Everything :func:`assign_catalog` did; :meth:`summary` is the CLI's JSON."""

    problem: Problem
    config: AssignConfig
    solution: Solution
    choice: np.ndarray
    loop: PlanLoop | None
    idle: np.ndarray
    wall_s: float
    solve_wall_s: float

    def summary(self) -> dict:
        """JSON-ready report (see ``docs/assignment.md``)."""
        p, c, sol = self.problem, self.problem.cands, self.solution
        ids = p.model.arrays.ids
        weight = p.weight_of(self.choice)
        out = self.loop.outcome if self.loop else None
        idle = {r: int((self.idle == r).sum()) for r in IDLE_REASONS if (self.idle == r).any()}
        return {
            **p.counts(),
            "fold_hits": int(len(p.fold_hits)),
            "method": self.config.method,
            "status": sol.status,
            "assigned": int(len(self.choice)),
            "weight": weight,
            "solver_weight": sol.weight,
            "weight_upper_bound": sol.upper_bound,
            # a bound that overflowed (weights near 1e308) proves nothing: its gap is
            # undefined (NaN, "n/a" on the command line), never a false 0 %
            "solver_gap": sol.gap if np.isfinite(sol.upper_bound) else math.nan,
            "gap": _gap_to(weight, sol.upper_bound),
            "nodes": sol.nodes,
            "robots": int(p.n_robots),
            "robots_used": int(len(np.unique(c.robot[self.choice]))),
            "planned": out is not None,
            # an empty catalog plans nothing: its completeness is undefined (None), not NaN
            "planned_completeness": _completeness(out),
            "collisions": int(out.collisions) if out is not None else None,
            "rounds": self.loop.rounds if self.loop else 0,
            "given_up": self.loop.given_up if self.loop else [],
            "idle": idle,
            "idle_robots": [
                {"robot": int(ids[i]), "reason": str(self.idle[i])}
                for i in np.flatnonzero(self.idle != "")
            ],
            "wall_s": self.wall_s,
            "timings": {**p.timings, "solve_s": self.solve_wall_s},
            "rounds_detail": self.loop.history if self.loop else [],
            "assignments": assignment_records(p, self.choice),
            "config": asdict(self.config),
        }


def _gap_to(weight: float, bound: float) -> float:
    """``(bound - weight) / bound`` (at least 0); NaN when either is not finite."""
    if not (np.isfinite(weight) and np.isfinite(bound)):
        return math.nan
    return max(0.0, (bound - weight) / max(bound, 1e-12))


def _completeness(outcome) -> float | None:
    """The planned completeness, or None when unplanned or undefined (no target)."""
    if outcome is None:
        return None
    value = float(outcome.completeness)
    return value if math.isfinite(value) else None


def solver_for(problem: Problem, config: AssignConfig):
    """``solve(forbidden=, fixed=) -> Solution`` for the configured method."""
    if config.method == "greedy":
        return lambda forbidden=None, fixed=None: solve_greedy(problem, forbidden, fixed)

    def ilp(forbidden=None, fixed=None):
        return solve_exact(problem, config.time_limit_s, forbidden=forbidden, fixed=fixed)

    return ilp


def assign_catalog(
    model,
    catalog: Catalog,
    config: AssignConfig | None = None,
    run_config=None,
    problem: Problem | None = None,
) -> AssignResult:
    """Choose, plan and explain the assignment of ``catalog`` on ``model``'s layout.

    Parameters
    ----------
    model : CollisionModel
    catalog : Catalog
    config : AssignConfig, optional
    run_config : RunConfig, optional
        Planner settings (default ``RunConfig()``).
    problem : Problem, optional
        A problem already built for this catalog (to compare methods on one build);
        ``wall_s`` then excludes the build.

    Returns
    -------
    AssignResult
    """
    config = config or AssignConfig()
    t0 = time.perf_counter()
    if problem is None:
        problem = build_problem(model, catalog, margin=config.margin_mm)
    solve = solver_for(problem, config)
    t1 = time.perf_counter()
    sol = solve()
    filled = fill_choice(problem, sol.choice, problem.usable)  # maximal even after a time limit
    weight = problem.weight_of(filled)
    bound = max(sol.upper_bound, weight)
    gap = max(0.0, (bound - weight) / max(bound, 1e-12))
    first = Solution(filled, weight, bound, gap, sol.status, sol.wall_s, sol.nodes)
    solve_wall = time.perf_counter() - t1
    loop = None
    forbidden = np.zeros(len(problem.cands), bool)
    choice = first.choice
    if config.plan:
        from astrobot_mnf.coordination import RunConfig

        loop = plannable_assignment(
            problem, solve, first, run_config or RunConfig(), config.max_rounds
        )
        choice, forbidden = loop.choice, loop.forbidden
    idle = idle_reasons(problem, choice, forbidden)
    return AssignResult(
        problem, config, first, choice, loop, idle, time.perf_counter() - t0, solve_wall
    )


def idle_reasons(problem: Problem, choice: np.ndarray, forbidden: np.ndarray) -> np.ndarray:
    """Per robot: ``""`` if it has a target in ``choice``, else why not (:data:`IDLE_REASONS`)."""
    c = problem.cands
    n = problem.n_robots
    out = np.full(n, "", dtype=object)
    busy = np.zeros(n, bool)
    busy[c.robot[choice]] = True
    st = _State(problem, problem.usable & ~forbidden)
    for a in choice:
        st.take(int(a))
    has_cand = np.bincount(c.robot, minlength=n) > 0
    usable = np.bincount(c.robot[problem.usable], minlength=n) > 0
    lost = np.bincount(c.robot[forbidden], minlength=n) > 0
    allowed = problem.usable & ~forbidden
    free_target = allowed & ~st.target_busy[c.target]
    fits = np.array([st.can_take(int(a), folds=True) for a in np.flatnonzero(free_target)], bool)
    n_free = np.bincount(c.robot[free_target], minlength=n) > 0
    n_fits = np.bincount(c.robot[np.flatnonzero(free_target)[fits]], minlength=n) > 0
    offline = problem.model.arrays.offline
    for i in np.flatnonzero(~busy):
        if offline[i]:
            out[i] = "offline"
        elif not has_cand[i]:
            out[i] = "no_reachable_target"
        elif not usable[i]:
            out[i] = "obstacles"
        elif n_fits[i]:
            out[i] = "unexplained"
        elif lost[i]:
            out[i] = "given_up"
        elif not n_free[i]:
            out[i] = "targets_taken"
        else:
            out[i] = "all_conflicting"
    return out
