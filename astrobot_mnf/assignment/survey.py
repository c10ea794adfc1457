"""Lexicographic survey assignment: priority classes first to last, calibration held.

The program of :mod:`.survey_model` is solved by HiGHS (``scipy.optimize.milp``)
once per priority class, highest first: stage ``p`` maximises the completed
weight of class ``p`` subject to every higher class keeping the weight its own
stage reached (a row ``sum_{t in q} w_t z_t >= W_q``), so no class is traded for
any amount of a lower one and no big-M weighting (which loses precision) is used.

The calibration minimums are hard rows. When they cannot be met (HiGHS proves
the first stage infeasible) a shortfall stage first minimises the total shortfall
``sum s``; with ``best_effort`` the classes are then solved with the total held
at that minimum, otherwise :class:`CalibrationError` says which exposure and
region lacks how many targets of which type.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from astrobot_mnf.assignment.ilp import Solution
from astrobot_mnf.assignment.problem import Problem
from astrobot_mnf.assignment.survey_model import WHOLE_FIELD, Requirements, SurveyModel, build_model
from astrobot_mnf.errors import InputError

#: HiGHS stops at this relative gap; with integer weights below 1e6 that is exact.
MIP_REL_GAP = 1e-6
#: A higher class may lose this fraction of its weight to rounding in later stages.
HOLD_TOL = 1e-9


class CalibrationError(InputError):
    """The calibration minimums cannot be met."""


@dataclass
class SurveySolution:
    """The answer of :func:`solve_survey`.

    Attributes
    ----------
    choices : list of ndarray of int
        Chosen candidates of each exposure.
    classes : list of dict
        Per priority class, highest first: ``priority``, ``weight``,
        ``upper_bound`` (HiGHS's dual bound with the higher classes held),
        ``gap``, ``status``, ``wall_s``, ``nodes``.
    shortfall : float
        The least total calibration shortfall (0 when every minimum is met).
    status : str
        ``optimal`` when every class stage was proven optimal, else the first
        other stage status (``time_limit``, ``infeasible``, ...).
    wall_s : float
    """

    choices: list
    classes: list = field(default_factory=list)
    shortfall: float = 0.0
    status: str = "optimal"
    wall_s: float = 0.0


def _milp(model: SurveyModel, objective, lb, ub, extra, time_limit, relax: bool = False):
    """One HiGHS solve maximising ``objective``; ``extra`` rows ``(a, b)`` are ``a v <= b``;
    ``relax``: the LP relaxation (its optimum bounds the integer program's)."""
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import csr_array, vstack

    a, b = model.a_ub, model.b_ub
    if extra:
        a = vstack([a, csr_array(np.array([r for r, _ in extra]))], format="csr")
        b = np.concatenate([b, [v for _, v in extra]])
    integrality = np.zeros(model.n_vars) if relax else np.ones(model.n_vars)
    integrality[model.s_slice()] = 0
    return milp(
        -objective,
        integrality=integrality,
        bounds=Bounds(lb, ub),
        constraints=LinearConstraint(a, -np.inf, b),
        options={"time_limit": float(time_limit), "mip_rel_gap": MIP_REL_GAP, "disp": False},
    )


def _bounds(model: SurveyModel, forbidden, fixed, relaxed: bool):
    lb, ub = np.zeros(model.n_vars), np.ones(model.n_vars)
    m = len(model.cols)
    for e in range(model.k):
        xs = slice(e * m, (e + 1) * m)
        if forbidden is not None:
            ub[xs] = np.where(forbidden[e][model.cols], 0.0, 1.0)
        if fixed is not None and len(fixed[e]):
            lb[xs] = np.isin(model.cols, fixed[e]).astype(float)
            ub[xs] = np.maximum(ub[xs], lb[xs])
    need = np.tile([float(g.need) for g in model.groups], model.k)
    ub[model.s_slice()] = need if relaxed else 0.0
    return lb, ub


_STATUS = {0: "optimal", 1: "time_limit", 2: "infeasible", 3: "unbounded"}


def solve_survey(
    problem: Problem,
    req: Requirements,
    time_limit: float = 10.0,
    forbidden: np.ndarray | None = None,
    fixed: list | None = None,
    raise_unmet: bool = True,
) -> SurveySolution:
    """The lexicographically best K-exposure assignment (see the module docstring).

    Parameters
    ----------
    problem : Problem
    req : Requirements
    time_limit : float
        Seconds for each stage's integer program.
    forbidden : ndarray of bool, shape (K, C), optional
        Candidates that exposure ``e`` may not use.
    fixed : list of K int arrays, optional
        Candidates exposure ``e`` must use.
    raise_unmet : bool
        Raise :class:`CalibrationError` for unmet minimums unless ``req.best_effort``.

    Returns
    -------
    SurveySolution

    Raises
    ------
    CalibrationError
        The minimums cannot all be met (and neither ``best_effort`` nor
        ``raise_unmet=False``).
    """
    t0 = time.perf_counter()
    model = build_model(problem, req, problem.usable)
    if model.n_vars == 0:  # nothing reachable and nothing required
        return SurveySolution([np.zeros(0, np.intp)] * model.k, [], 0.0, "optimal", 0.0)
    classes = sorted({int(p) for p in problem.catalog.priority[model.targets]}, reverse=True)
    held: list = []
    cls: list = []
    shortfall, x = 0.0, None
    lb, ub = _bounds(model, forbidden, fixed, relaxed=False)
    for k, pri in enumerate(classes or [0]):
        obj = model.class_objective(pri)
        t = time.perf_counter()
        res = _milp(model, obj, lb, ub, held, time_limit)
        if k == 0 and res.status == 2 and model.groups:
            shortfall, short_of, lb, ub, held = _relax(model, forbidden, fixed, time_limit)
            if shortfall > 0 and raise_unmet and not req.best_effort:
                raise CalibrationError(_unmet_message(model, shortfall, short_of))
            res = _milp(model, obj, lb, ub, held, time_limit)
        if res.x is None:  # infeasible, or stopped before any answer
            status = "time_limit_no_solution" if res.status == 1 else _STATUS.get(res.status, "")
            status = status or f"status_{res.status}"
            return SurveySolution([np.zeros(0, np.intp)] * model.k, [], shortfall, status,
                                  time.perf_counter() - t0)  # fmt: skip
        weight = math.fsum(obj * res.x)  # exact: the same on every CPU
        dual = getattr(res, "mip_dual_bound", None)
        bound = max(weight, -float(dual)) if dual is not None and np.isfinite(dual) else weight
        held.append((-obj, -(weight * (1 - HOLD_TOL)) + HOLD_TOL))
        gap = max(0.0, (bound - weight) / max(abs(bound), 1e-12))
        status = _STATUS.get(res.status, f"status_{res.status}")
        nodes = int(getattr(res, "mip_node_count", 0) or 0)
        wall = time.perf_counter() - t
        row = {"priority": pri, "weight": weight, "upper_bound": bound, "gap": gap,
               "status": status, "wall_s": wall, "nodes": nodes}  # fmt: skip
        cls.append(row)
        x = res.x
    stages = [c["status"] for c in cls]
    status = (
        "optimal"
        if all(s == "optimal" for s in stages)
        else next(s for s in stages if s != "optimal")
    )
    return SurveySolution(model.choices(x[: model.n_x]), cls, shortfall, status,
                          time.perf_counter() - t0)  # fmt: skip


def _relax(model: SurveyModel, forbidden, fixed, time_limit):
    """Minimise the total shortfall: the least total, its split over (exposure, group),
    the relaxed bounds, and the row that holds the total at its minimum."""
    lb, ub = _bounds(model, forbidden, fixed, relaxed=True)
    obj = np.zeros(model.n_vars)
    obj[model.s_slice()] = -1.0  # maximise minus the shortfall
    res = _milp(model, obj, lb, ub, [], time_limit)
    if res.x is None:
        return float("inf"), None, lb, ub, []
    short = -math.fsum(obj * res.x)
    return short, res.x[model.s_slice()], lb, ub, [(-obj, short + 1e-6)]


def _unmet_message(model: SurveyModel, shortfall: float, s) -> str:
    """Which exposure and group lacks how many (from the least-shortfall solution)."""
    parts = []
    if s is not None:
        n_g = len(model.groups)
        for r in np.flatnonzero(s > 0.5):
            e, g = divmod(int(r), n_g)
            grp = model.groups[g]
            where = "the field" if grp.where == WHOLE_FIELD else f"region {grp.where!r}"
            lack = int(round(float(s[r])))
            have = grp.need - lack
            exp = f"exposure {e + 1}: " if model.k > 1 else ""
            parts.append(f"{exp}{where} lacks {lack} {grp.kind} (at most {have} of {grp.need})")
    head = "calibration minimums cannot be met"
    if shortfall == float("inf"):
        return f"{head}: no assignment at all (fixed or forbidden candidates)"
    return (
        f"{head} ({int(round(shortfall))} short in total): "
        + "; ".join(parts)
        + (" (use --best-effort to assign anyway)")
    )


def exposure_solver(problem: Problem, req: Requirements, time_limit: float, choices: list, e: int):
    """``solve(forbidden=, fixed=) -> Solution`` for exposure ``e``, the others held.

    The plannability loop (:mod:`.plannability`) re-assigns one exposure around
    robots the planner could not bring home; the other exposures keep their choice,
    so the completion of multi-visit targets is solved with them in place.
    """
    k = req.exposures
    banned = np.zeros((k, len(problem.cands)), bool)

    def solve(forbidden=None, fixed=None) -> Solution:
        t0 = time.perf_counter()
        fb = banned.copy()
        if forbidden is not None:
            fb[e] = forbidden
        fx = [choices[j] if j != e else (fixed if fixed is not None else []) for j in range(k)]
        sol = solve_survey(problem, req, time_limit, fb, fx, raise_unmet=False)
        choice = sol.choices[e]
        # anything without an answer makes the loop re-solve without the fixed candidates
        ok = sol.status in ("optimal", "time_limit")
        status = sol.status if ok else f"status_{sol.status}"
        w = problem.weight_of(choice)
        return Solution(choice, w, w, 0.0, status, time.perf_counter() - t0)

    return solve
