"""The exact method: bounds first, a restricted integer program, then the full one.

Dense catalogs make the integer program large while its answer is nearly obvious:
almost every robot can take one of its most valuable targets. The stages, each
skipped when an earlier one is already proven optimal:

1. greedy (:func:`~astrobot_mnf.assignment.greedy.solve_greedy`) gives a lower bound;
2. the *robot bound* ``U`` (every robot takes its most valuable allowed candidate);
3. only when greedy is within :data:`DENSE_GAP` of ``U`` (a dense catalog): the
   integer program over each robot's most valuable candidates, then the LP
   relaxation of the full program, which may lower ``U``;
4. the full integer program, with the time that is left.

A stage's answer is optimal when its weight reaches ``U``; otherwise the best
answer found is returned with the gap to the smallest proven bound (``U`` or the
full program's dual bound). The answer is never worse than greedy's.
"""

from __future__ import annotations

import time

import numpy as np

from astrobot_mnf.assignment.greedy import robot_bound, solve_greedy
from astrobot_mnf.assignment.ilp import Solution, _gap, solve_ilp
from astrobot_mnf.assignment.problem import Problem

#: Weights within this of the bound count as reaching it.
EPS = 1e-9
#: Greedy within this fraction of the robot bound marks a dense catalog (stage 3 runs).
DENSE_GAP = 0.02


def _top_columns(problem: Problem, forbidden) -> np.ndarray:
    """Boolean ``(C,)``: the allowed candidates of the largest weight of their robot."""
    c = problem.cands
    allowed = problem.usable if forbidden is None else problem.usable & ~forbidden
    best = np.full(problem.n_robots, -np.inf)
    np.maximum.at(best, c.robot[allowed], c.weight[allowed])
    return allowed & (c.weight >= best[c.robot] - EPS)


def solve_exact(problem: Problem, time_limit: float = 10.0, forbidden=None, fixed=None) -> Solution:
    """The best-weight assignment with a proven bound (see the module docstring).

    Parameters
    ----------
    problem : Problem
    time_limit : float
        Seconds for the full integer program (the restricted one gets a third).
    forbidden : ndarray of bool, optional
    fixed : ndarray of int, optional

    Returns
    -------
    Solution
        ``status`` names the stage that proved optimality (``optimal_robot_bound``,
        ``optimal_lp_bound``, ``optimal_restricted``, ``optimal``) or ``time_limit``.
    """
    t0 = time.perf_counter()

    def done(sol: Solution, bound: float, status: str) -> Solution:
        bound = max(bound, sol.weight)
        wall = time.perf_counter() - t0
        return Solution(
            sol.choice, sol.weight, bound, _gap(sol.weight, bound), status, wall, sol.nodes
        )

    best = solve_greedy(problem, forbidden, fixed, bound=False)
    bound = robot_bound(problem, forbidden)
    if best.weight >= bound - EPS:
        return done(best, bound, "optimal_robot_bound")
    top = _top_columns(problem, forbidden)
    if bound - best.weight < DENSE_GAP * bound and top.sum() < problem.usable.sum():
        # dense: the robot bound is nearly met, so the answer likely uses top candidates
        sub = solve_ilp(problem, time_limit / 3, forbidden, fixed, columns=top)
        best = sub if sub.weight > best.weight else best
        if best.weight >= bound - EPS:
            return done(best, bound, "optimal_restricted")
        lp = solve_ilp(problem, time_limit, forbidden=forbidden, fixed=fixed, relax=True)
        bound = min(bound, lp.upper_bound) if lp.status == "relaxed" else bound
        if best.weight >= bound - EPS:
            return done(best, bound, "optimal_lp_bound")
    full = solve_ilp(problem, time_limit, forbidden, fixed)
    if full.status in ("optimal", "time_limit"):
        bound = min(bound, full.upper_bound)
    if full.weight > best.weight:
        best = full
    if best.weight >= bound - max(EPS, 1e-6 * bound):
        return done(best, bound, "optimal")
    # stopped by the time limit: the LP relaxation may still tighten the reported gap
    lp = solve_ilp(problem, time_limit, forbidden=forbidden, fixed=fixed, relax=True)
    bound = min(bound, lp.upper_bound) if lp.status == "relaxed" else bound
    return done(best, bound, "time_limit")
