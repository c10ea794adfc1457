"""Exact assignment: a binary integer program solved by HiGHS (``scipy.optimize.milp``).

One binary ``x_a`` per usable candidate ``a`` (robot ``r(a)``, target ``t(a)``,
weight ``w_a``)::

    maximise    sum_a w_a x_a
    subject to  sum_{a: r(a) = i} x_a <= 1                    every robot i
                sum_{a: t(a) = k} x_a <= 1                    every target k
                x_a + sum_{b in C_j(a)} x_b <= 1              every candidate a, robot j
                x_a - sum_{b: r(b) = j} x_b <= 0              every fold hit (a, j)
                x_a = 0                                       forbidden candidates

``C_j(a)`` is the set of robot ``j``'s candidates that collide with ``a``. Since
robot ``j`` takes at most one of them, ``{a} + C_j(a)`` is a clique of the
conflict graph, and the one row replaces the ``|C_j(a)|`` pairwise rows
``x_a + x_b <= 1`` with a tighter LP relaxation. Rows are written from both sides
of every robot pair. A fold hit ``(a, j)`` means the robot of ``a`` touches robot
``j`` standing folded, so ``j`` must then get a target (one that does not collide
with ``a``, by the clique rows).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from astrobot_mnf.assignment.problem import Problem


@dataclass(frozen=True)
class Solution:
    """A solver's answer.

    Attributes
    ----------
    choice : ndarray of int
        Chosen candidate indices.
    weight : float
        Their total weight.
    upper_bound : float
        A proven upper bound on the best weight (the MIP dual bound, or the LP
        relaxation for the greedy solver).
    gap : float
        ``(upper_bound - weight) / max(upper_bound, 1e-12)``.
    status : str
        ``optimal``, ``time_limit``, ``greedy`` ...
    wall_s : float
    nodes : int
        Branch-and-bound nodes (0 for greedy).
    """

    choice: np.ndarray
    weight: float
    upper_bound: float
    gap: float
    status: str
    wall_s: float
    nodes: int = 0


def _rows(problem: Problem):
    """Sparse ``A`` (COO parts) and right-hand sides ``b`` of ``A x <= b``."""
    c = problem.cands
    n_c = len(c)
    ri, ci, vi, rhs = [], [], [], []
    n_rows = 0

    def add_groups(keys, cols, vals, bound):
        nonlocal n_rows
        uniq, inv = np.unique(keys, return_inverse=True)
        ri.append(n_rows + inv)
        ci.append(cols)
        vi.append(vals)
        rhs.append(np.full(len(uniq), bound))
        n_rows += len(uniq)

    all_c = np.arange(n_c)
    ones = np.ones(n_c)
    add_groups(c.robot, all_c, ones, 1.0)
    add_groups(c.target, all_c, ones, 1.0)
    e = problem.conflicts
    if len(e):
        n = problem.n_robots
        for a, b in ((e[:, 0], e[:, 1]), (e[:, 1], e[:, 0])):
            # one clique row per (candidate a, robot of b): a and b's in that row
            key = a.astype(np.int64) * n + c.robot[b]
            uniq, first = np.unique(key, return_index=True)
            keys = np.concatenate([key[first], key])
            cols = np.concatenate([a[first], b])
            add_groups(keys, cols, np.ones(len(cols)), 1.0)
    fh = problem.fold_hits
    if len(fh):
        # row h: x_a - sum over robot j's candidates
        order = np.argsort(c.robot, kind="stable")
        indptr = np.searchsorted(c.robot[order], np.arange(problem.n_robots + 1))
        j = fh[:, 1]
        cnt = indptr[j + 1] - indptr[j]
        rows = np.repeat(np.arange(len(fh)), cnt)
        pos = np.repeat(indptr[j] - (np.cumsum(cnt) - cnt), cnt) + np.arange(int(cnt.sum()))
        keys = np.concatenate([np.arange(len(fh)), rows])
        cols = np.concatenate([fh[:, 0], order[pos]])
        vals = np.concatenate([np.ones(len(fh)), -np.ones(len(pos))])
        add_groups(keys, cols, vals, 0.0)
    return (np.concatenate(ri), np.concatenate(ci), np.concatenate(vi)), np.concatenate(rhs)


def constraint_matrix(problem: Problem):
    """``(A, b)`` of ``A x <= b`` over all candidates, built once per problem."""
    from scipy.sparse import csr_array

    if "matrix" not in problem.cache:
        (r, col, v), rhs = _rows(problem)
        a = csr_array((v, (r, col)), shape=(len(rhs), len(problem.cands)))
        problem.cache["matrix"] = (a, rhs)
    return problem.cache["matrix"]


def _restrict(a, rhs, cols: np.ndarray):
    """Rows of ``A[:, cols]`` that still constrain binaries (2+ entries, or ``<= 0``)."""
    sub = a[:, cols].tocsr()
    nnz = np.diff(sub.indptr)
    keep = (nnz >= 2) | ((nnz == 1) & (rhs < 1))
    return sub[keep], rhs[keep]


def solve_ilp(
    problem: Problem,
    time_limit: float = 10.0,
    forbidden: np.ndarray | None = None,
    fixed: np.ndarray | None = None,
    mip_rel_gap: float = 1e-6,
    relax: bool = False,
    columns: np.ndarray | None = None,
) -> Solution:
    """The best-weight assignment (within ``time_limit`` seconds), by HiGHS.

    Parameters
    ----------
    problem : Problem
    time_limit : float
        HiGHS time limit (s); the best solution found so far is returned, with its
        gap to the dual bound.
    forbidden : ndarray of bool, shape (C,), optional
        Candidates that may not be chosen.
    fixed : ndarray of int, optional
        Candidates that must be chosen.
    mip_rel_gap : float
        Relative gap at which HiGHS stops.
    relax : bool
        Solve the LP relaxation only (its optimum is an upper bound).
    columns : ndarray of bool, shape (C,), optional
        Solve over these candidates only (the others are 0); the bound is then the
        restricted problem's.

    Returns
    -------
    Solution
    """
    from scipy.optimize import Bounds, LinearConstraint, milp

    t0 = time.perf_counter()
    c = problem.cands
    allowed = problem.usable.copy()
    if forbidden is not None:
        allowed &= ~forbidden
    if columns is not None:
        allowed &= columns
    lb = np.zeros(len(c))
    if fixed is not None and len(fixed):
        allowed[fixed] = True
        lb[fixed] = 1.0
    cols = np.flatnonzero(allowed)
    if not cols.size:
        return Solution(np.zeros(0, np.intp), 0.0, 0.0, 0.0, "optimal", time.perf_counter() - t0)
    a, rhs = _restrict(*constraint_matrix(problem), cols)
    w = c.weight[cols]
    res = milp(
        -w,
        integrality=np.zeros(cols.size) if relax else np.ones(cols.size),
        bounds=Bounds(lb[cols], np.ones(cols.size)),
        constraints=LinearConstraint(a, -np.inf, rhs) if len(rhs) else None,
        options={"time_limit": float(time_limit), "mip_rel_gap": mip_rel_gap, "disp": False},
    )
    wall = time.perf_counter() - t0
    if res.x is None:
        status = "time_limit_no_solution" if res.status == 1 else f"status_{res.status}"
        return Solution(np.zeros(0, np.intp), 0.0, float(w.sum()), 1.0, status, wall)
    if relax:
        return Solution(np.zeros(0, np.intp), 0.0, -float(res.fun), 1.0, "relaxed", wall)
    choice = cols[res.x > 0.5]
    weight = problem.weight_of(choice)
    dual = getattr(res, "mip_dual_bound", None)
    bound = -float(dual) if dual is not None and np.isfinite(dual) else weight
    bound = max(bound, weight)
    status = {0: "optimal", 1: "time_limit"}.get(res.status, f"status_{res.status}")
    nodes = int(getattr(res, "mip_node_count", 0) or 0)
    return Solution(choice, weight, bound, _gap(weight, bound), status, wall, nodes)


def _gap(weight: float, bound: float) -> float:
    return max(0.0, (bound - weight) / max(abs(bound), 1e-12))
