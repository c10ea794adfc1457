"""Several exposures of one field: a committed sequence, bounded by the joint program.

The joint program of :mod:`.survey_model` over K exposures is exact but, on a
500-robot field with thousands of targets, too large for HiGHS to close in
seconds (three exposures of 3,000 targets on sdss-v-wok: no useful incumbent in
60 s per class on the shared machine). So K > 1 is solved in two parts:

1. **A feasible answer, exposure by exposure.** Exposure ``e`` (``R = K - e``
   exposures left, this one included) is the exact lexicographic one-exposure
   program (:func:`~.survey.solve_survey`) in which a target needing ``v``
   visits is worth ``w / v`` per visit and may start only if ``v <= R``; a
   target once started keeps its candidate (fixed) until all its visits are
   observed, so every started target completes. The calibration minimums hold
   in every exposure; idle robots then take free calibration targets.
2. **Exposure by exposure again** (:func:`improve_exposures`): each exposure in
   turn is re-solved by the exact lexicographic program of the joint completion
   with the other exposures held as they are; a re-solve is kept only when it is
   lexicographically better, so the answer never gets worse (on the acceptance
   field one pass raised the classes from 1130 / 463 / 452 to 1133 / 536 / 458).
3. **A proven bound.** Per class, highest first, the LP relaxation of the joint
   program with every higher class held at the answer's weight bounds what any
   K-exposure assignment could complete in that class; the reported gap is
   against it. It is solved as the exposure-averaged LP
   (:func:`~.survey_model.averaged_model`): the same value, K times fewer columns.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from astrobot_mnf.assignment.greedy import fill_choice
from astrobot_mnf.assignment.problem import Problem
from astrobot_mnf.assignment.survey import HOLD_TOL, SurveySolution, _bounds, solve_survey
from astrobot_mnf.assignment.survey_model import Requirements, averaged_model


def completed_targets(problem: Problem, choices: list) -> np.ndarray:
    """Boolean per catalog row: observed in at least ``visits`` exposures."""
    cat = problem.catalog
    seen = np.zeros(len(cat), np.int64)
    for ch in choices:
        np.add.at(seen, problem.cands.target[np.asarray(ch, np.intp)], 1)
    return seen >= cat.visits


def class_weights(problem: Problem, choices: list) -> dict[int, float]:
    """Completed weight per priority class (every class of the catalog, highest first)."""
    cat = problem.catalog
    done = completed_targets(problem, choices)
    return {
        int(p): float(cat.weight[done & (cat.priority == p)].sum())
        for p in sorted(set(cat.priority.tolist()), reverse=True)
    }


def sequential_exposures(problem: Problem, req: Requirements, time_limit: float) -> list:
    """Part 1 of the module docstring: the K choices."""
    cat, c = problem.catalog, problem.cands
    k = req.exposures
    one = replace(req, exposures=1)
    calib = cat.calibration
    left = cat.visits.copy()
    commit = np.full(len(cat), -1, np.intp)  # candidate of a started, unfinished target
    seen_calib = np.zeros(len(cat), bool)
    choices = []
    for e in range(k):
        rest = k - e
        fresh = (commit < 0) & (left == cat.visits) & (cat.visits <= rest) & ~calib
        started = commit[commit >= 0]
        # a started target keeps its candidate; anything else may be observed, but only
        # fresh targets (that can still complete) and unseen calibration targets count:
        # a folded neighbour in the way can always go back to an old target
        forbidden = (commit[c.target] >= 0) & ~np.isin(np.arange(len(c)), started)
        value = np.where(fresh, cat.weight / cat.visits, 0.0)
        value = np.where(calib & ~seen_calib, cat.weight, value)
        sub = replace(problem, catalog=replace(cat, weight=value, visits=np.ones(len(cat), int)))
        sol = solve_survey(sub, one, time_limit, forbidden[None], [started])
        choice = fill_choice(problem, sol.choices[0], problem.usable & ~forbidden & calib[c.target])
        choices.append(choice)
        t = c.target[choice]
        go = (fresh[t] | (commit[t] >= 0)) & ~calib[t]
        left[t[go]] -= 1
        commit[t[go]] = np.where(left[t[go]] > 0, choice[go], -1)
        seen_calib[t[calib[t]]] = True
    return choices


def improve_exposures(
    problem: Problem, req: Requirements, choices: list, time_limit: float, passes: int = 1
) -> list:
    """Part 2 of the module docstring: ``passes`` rounds of one exact re-solve per exposure.

    Exposure ``e`` is re-solved by :func:`~.survey.solve_survey` over the joint
    program with every other exposure's candidates fixed and the rest of theirs
    forbidden (HiGHS's presolve then leaves one exposure's columns), so a target
    seen elsewhere is completed by ``e`` when that is worth it. Kept only when the
    class weights, highest class first, compare better than before.
    """
    k, n_c = req.exposures, len(problem.cands)
    c, calib = problem.cands, problem.catalog.calibration
    choices = list(choices)
    for _ in range(passes):
        for e in range(k):
            forbidden = np.zeros((k, n_c), bool)
            fixed = []
            for j in range(k):
                fixed.append(np.zeros(0, np.intp) if j == e else choices[j])
                if j != e:
                    forbidden[j] = ~np.isin(np.arange(n_c), choices[j])
            sol = solve_survey(problem, req, time_limit, forbidden, fixed, raise_unmet=False)
            if sol.status not in ("optimal", "time_limit") or len(sol.choices) != k:
                continue
            mine = fill_choice(problem, sol.choices[e], problem.usable & calib[c.target])
            trial = [mine if j == e else choices[j] for j in range(k)]
            if _lex(class_weights(problem, trial)) > _lex(class_weights(problem, choices)):
                choices = trial
    return choices


def _lex(weights: dict) -> tuple:
    """Class weights, highest class first, rounded so that float noise never counts."""
    return tuple(round(w, 6) for w in weights.values())


def solve_exposures(
    problem: Problem, req: Requirements, time_limit: float, passes: int = 1
) -> SurveySolution:
    """K exposures: the committed sequence, ``passes`` rounds of :func:`improve_exposures`,
    and the gap per class to the joint LP bound."""
    t0 = time.perf_counter()
    choices = sequential_exposures(problem, req, time_limit)
    choices = improve_exposures(problem, req, choices, time_limit, passes)
    weights = class_weights(problem, choices)
    model = averaged_model(problem, req)  # the joint LP's value, a K-th of its size
    lb, ub = _bounds(model, None, None, relaxed=False)
    held: list = []
    classes = []
    for pri, weight in weights.items():
        t = time.perf_counter()
        obj = model.class_objective(pri)
        bound = _lp_bound(model, obj, lb, ub, held, time_limit)
        if math.isfinite(bound):  # else the LP ran out of time: no bound, gap n/a
            bound = max(bound, weight)
        gap = max(0.0, (bound - weight) / max(abs(bound), 1e-12)) if math.isfinite(bound) else bound
        classes.append(
            {"priority": pri, "weight": weight, "upper_bound": bound, "gap": gap,
             "status": "optimal" if gap <= 1e-9 else "heuristic",
             "bound": "joint LP relaxation", "wall_s": time.perf_counter() - t, "nodes": 0}
        )  # fmt: skip
        held.append((-obj, -(weight * (1 - HOLD_TOL)) + HOLD_TOL))
    status = "optimal" if all(r["status"] == "optimal" for r in classes) else "heuristic"
    return SurveySolution(choices, classes, 0.0, status, time.perf_counter() - t0)


def _lp_bound(model, objective, lb, ub, held, time_limit) -> float:
    """The LP relaxation's optimum (HiGHS interior point: several times faster than the
    simplex on these programs), or NaN when the time limit stops it."""
    from scipy.optimize import linprog
    from scipy.sparse import csr_array, vstack

    a, b = model.a_ub, model.b_ub
    if held:
        a = vstack([a, csr_array(np.array([r for r, _ in held]))], format="csr")
        b = np.concatenate([b, [v for _, v in held]])
    res = linprog(
        -objective, A_ub=a, b_ub=b, bounds=np.stack([lb, ub], axis=1), method="highs-ipm",
        options={"time_limit": float(time_limit)},
    )  # fmt: skip
    return float(-res.fun) if res.status == 0 else float("nan")
