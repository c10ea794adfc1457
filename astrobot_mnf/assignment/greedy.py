"""Greedy assignment (the baseline) and the fill pass that makes any choice maximal.

Greedy takes candidates by descending weight; among equal weights it prefers the
candidate with the fewest conflicts, then the robot with the fewest options. It
accepts a candidate when its robot and target are free and it collides with no
accepted one; fold requirements (a neighbour that must move out of the way) are
settled afterwards: candidates whose neighbour stayed without a target are
dropped, and a fill pass takes every candidate that has become possible.
"""

from __future__ import annotations

import time

import numpy as np

from astrobot_mnf.assignment.ilp import Solution, _gap, solve_ilp
from astrobot_mnf.assignment.problem import Problem


def _adjacency(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """CSR ``(indptr, neighbours)`` of the conflict graph."""
    e = problem.conflicts
    n_c = len(problem.cands)
    src = np.concatenate([e[:, 0], e[:, 1]])
    dst = np.concatenate([e[:, 1], e[:, 0]])
    order = np.argsort(src, kind="stable")
    indptr = np.zeros(n_c + 1, dtype=np.intp)
    np.cumsum(np.bincount(src, minlength=n_c), out=indptr[1:])
    return indptr, dst[order]


def greedy_order(problem: Problem) -> np.ndarray:
    """Candidate indices in greedy preference order (usable ones only)."""
    c = problem.cands
    indptr, _ = _adjacency(problem)
    degree = np.diff(indptr)
    options = np.bincount(c.robot[problem.usable], minlength=problem.n_robots)[c.robot]
    idx = np.flatnonzero(problem.usable)
    order = np.lexsort((idx, options[idx], degree[idx], -c.weight[idx]))
    return idx[order]


class _State:
    """Accepted candidates with O(1) checks of robot, target and conflicts."""

    def __init__(self, problem: Problem, allowed: np.ndarray):
        c = problem.cands
        self.p = problem
        self.allowed = allowed
        self.indptr, self.nbr = _adjacency(problem)
        self.robot_busy = np.zeros(problem.n_robots, bool)
        self.target_busy = np.zeros(len(problem.catalog), bool)
        self.blocked = np.zeros(len(c), np.intp)  # accepted conflicting candidates
        self.chosen = np.zeros(len(c), bool)
        fh = problem.fold_hits
        order = np.argsort(fh[:, 0], kind="stable") if len(fh) else np.zeros(0, np.intp)
        self.fold_ptr = np.searchsorted(fh[order, 0], np.arange(len(c) + 1))
        self.fold_robot = fh[order, 1] if len(fh) else np.zeros(0, np.intp)

    def needs(self, a: int) -> np.ndarray:
        return self.fold_robot[self.fold_ptr[a] : self.fold_ptr[a + 1]]

    def can_take(self, a: int, folds: bool) -> bool:
        c = self.p.cands
        if not self.allowed[a] or self.chosen[a] or self.blocked[a]:
            return False
        if self.robot_busy[c.robot[a]] or self.target_busy[c.target[a]]:
            return False
        return not folds or bool(self.robot_busy[self.needs(a)].all())

    def take(self, a: int, on: bool = True) -> None:
        c = self.p.cands
        self.chosen[a] = on
        self.robot_busy[c.robot[a]] = on
        self.target_busy[c.target[a]] = on
        self.blocked[self.nbr[self.indptr[a] : self.indptr[a + 1]]] += 1 if on else -1

    def drop_unmet_folds(self) -> None:
        changed = True
        while changed:
            changed = False
            for a in np.flatnonzero(self.chosen):
                if not self.robot_busy[self.needs(a)].all():
                    self.take(int(a), on=False)
                    changed = True

    def fill(self, order: np.ndarray) -> None:
        """Take every candidate (in ``order``) that fits, until nothing changes."""
        changed = True
        while changed:
            changed = False
            for a in order:
                if self.can_take(int(a), folds=True):
                    self.take(int(a))
                    changed = True


def solve_greedy(problem: Problem, forbidden=None, fixed=None, bound: bool = True) -> Solution:
    """The greedy assignment; its upper bound is the LP relaxation of the ILP.

    Parameters
    ----------
    problem : Problem
    forbidden : ndarray of bool, optional
        Candidates that may not be chosen.
    fixed : ndarray of int, optional
        Candidates taken first, whatever their rank.
    bound : bool
        Compute the LP-relaxation upper bound (else the bound is the weight).
    """
    t0 = time.perf_counter()
    allowed = problem.usable.copy()
    if forbidden is not None:
        allowed &= ~forbidden
    st = _State(problem, allowed)
    for a in [] if fixed is None else fixed:
        st.take(int(a))
    order = greedy_order(problem)
    for a in order:
        if st.can_take(int(a), folds=False):
            st.take(int(a))
    st.drop_unmet_folds()
    st.fill(order)
    choice = np.flatnonzero(st.chosen)
    weight = problem.weight_of(choice)
    wall = time.perf_counter() - t0
    ub = weight
    if bound:
        lp = solve_ilp(problem, forbidden=forbidden, fixed=fixed, relax=True)
        ub = max(weight, lp.upper_bound)
    return Solution(choice, weight, ub, _gap(weight, ub), "greedy", wall)


def fill_choice(problem: Problem, choice: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """``choice`` plus every allowed candidate that fits beside it (greedy order)."""
    st = _State(problem, allowed)
    for a in choice:
        st.take(int(a))
    st.fill(greedy_order(problem))
    return np.flatnonzero(st.chosen)


def robot_bound(problem: Problem, forbidden=None) -> float:
    """An upper bound: every robot takes its most valuable allowed candidate."""
    c = problem.cands
    allowed = problem.usable if forbidden is None else problem.usable & ~forbidden
    best = np.zeros(problem.n_robots)
    np.maximum.at(best, c.robot[allowed], c.weight[allowed])
    return float(best.sum())
