"""A survey field end to end: solve the exposures, plan each one, report, write the plan.

:func:`assign_survey` is :func:`~astrobot_mnf.assignment.assign.assign_catalog` for
catalogs with target types, priority classes or visits, calibration minimums and
several exposures: the lexicographic solve (:mod:`.survey` for one exposure,
:mod:`.survey_multi` for several), then the plannability loop of
:mod:`.plannability` on every exposure in turn (a re-assignment re-solves that
exposure with the others held), then the calibration counts of the planned
configurations.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from astrobot_mnf.assignment.assign import AssignConfig
from astrobot_mnf.assignment.catalog import Catalog
from astrobot_mnf.assignment.ilp import Solution
from astrobot_mnf.assignment.output import assignment_records, write_targets
from astrobot_mnf.assignment.plannability import PlanLoop, plannable_assignment
from astrobot_mnf.assignment.problem import Problem, build_problem
from astrobot_mnf.assignment.survey import SurveySolution, exposure_solver, solve_survey
from astrobot_mnf.assignment.survey_model import Requirements, requirement_groups
from astrobot_mnf.assignment.survey_multi import class_weights, completed_targets, solve_exposures
from astrobot_mnf.atomic import write_text_atomic

#: The joint K-exposure program is solved exactly up to this many ``x`` variables;
#: larger fields take :func:`~.survey_multi.solve_exposures` (a sequence and its bound).
JOINT_LIMIT = 3000


def exposure_name(e: int) -> str:
    """File name of exposure ``e`` (0-based) in a plan directory."""
    return f"exposure-{e + 1}.csv"


def calibration_counts(problem: Problem, req: Requirements, choices: list) -> list[dict]:
    """Per exposure and requirement: ``exposure``, ``type``, ``region``, ``need``, ``have``."""
    c, cat = problem.cands, problem.catalog
    out = []
    for e, ch in enumerate(choices):
        ch = np.asarray(ch, np.intp)
        kind, robot = cat.type[c.target[ch]], c.robot[ch]
        for g in requirement_groups(problem, req):
            have = int(((kind == g.kind) & g.robots[robot]).sum())
            out.append(
                {"exposure": e + 1, "type": g.kind, "region": g.where, "need": g.need, "have": have}
            )
    return out


@dataclass
class SurveyResult:
    """Everything :func:`assign_survey` did; :meth:`summary` is the CLI's JSON."""

    problem: Problem
    req: Requirements
    config: AssignConfig
    solution: SurveySolution
    choices: list
    loops: list
    wall_s: float

    def unmet(self) -> list[dict]:
        """Calibration requirements the planned configurations miss."""
        return [
            r
            for r in calibration_counts(self.problem, self.req, self.choices)
            if r["have"] < r["need"]
        ]

    def summary(self) -> dict:
        """JSON-ready report (see ``docs/survey.md``)."""
        p, c, sol = self.problem, self.problem.cands, self.solution
        done = completed_targets(p, self.choices)
        science = p.catalog.type == "science"
        exposures = []
        for e, ch in enumerate(self.choices):
            loop: PlanLoop | None = self.loops[e] if self.loops else None
            out = loop.outcome if loop else None
            kinds = p.catalog.type[c.target[np.asarray(ch, np.intp)]]
            exposures.append(
                {
                    "exposure": e + 1,
                    "assigned": int(len(ch)),
                    "sky": int((kinds == "sky").sum()),
                    "standard": int((kinds == "standard").sum()),
                    "planned_completeness": _finite(out.completeness) if out else None,
                    "collisions": int(out.collisions) if out else None,
                    "rounds": loop.rounds if loop else 0,
                    "given_up": loop.given_up if loop else [],
                    "assignments": assignment_records(p, ch),
                }
            )
        return {
            **p.counts(),
            "robots": int(p.n_robots),
            "exposures_planned": self.req.exposures,
            "requirements": asdict(self.req),
            "status": sol.status,
            "classes": sol.classes,
            "solver_wall_s": sol.wall_s,
            "shortfall": sol.shortfall,
            "completed": int(done.sum()),
            "completed_science": int((done & science).sum()),
            "class_weights": {str(k): v for k, v in class_weights(p, self.choices).items()},
            "calibration": calibration_counts(p, self.req, self.choices),
            "unmet": self.unmet(),
            "exposures": exposures,
            "wall_s": self.wall_s,
            "timings": p.timings,
            "config": asdict(self.config),
        }


def _finite(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def assign_survey(
    model, catalog: Catalog, req: Requirements, config: AssignConfig | None = None, run_config=None
) -> SurveyResult:
    """Solve, plan and count the exposures of a survey field.

    Parameters
    ----------
    model : CollisionModel
    catalog : Catalog
        Focal-plane positions (project an RA/Dec catalog first: :mod:`.sky`).
    req : Requirements
    config : AssignConfig, optional
        ``time_limit_s`` applies to each stage's program; ``method`` is ignored
        (always the exact lexicographic program).
    run_config : RunConfig, optional

    Returns
    -------
    SurveyResult

    Raises
    ------
    CalibrationError
        The calibration minimums cannot be met (unless ``req.best_effort``).
    """
    config = config or AssignConfig()
    t0 = time.perf_counter()
    problem = build_problem(model, catalog, margin=config.margin_mm)
    tl = config.time_limit_s
    if req.exposures == 1 or req.exposures * int(problem.usable.sum()) <= JOINT_LIMIT:
        sol = solve_survey(problem, req, tl)
    else:
        sol = solve_exposures(problem, req, tl)
    choices = [np.asarray(ch, np.intp) for ch in sol.choices]
    loops = []
    if config.plan:
        from astrobot_mnf.coordination import RunConfig

        for e in range(req.exposures):
            solve = exposure_solver(problem, req, tl, choices, e)
            w = problem.weight_of(choices[e])
            first = Solution(choices[e], w, w, 0.0, sol.status, 0.0)
            loop = plannable_assignment(
                problem, solve, first, run_config or RunConfig(), config.max_rounds
            )
            choices[e] = loop.choice
            loops.append(loop)
    return SurveyResult(problem, req, config, sol, choices, loops, time.perf_counter() - t0)


def write_plan(result: SurveyResult, directory: str | Path, summary: dict) -> list[Path]:
    """One targets file per exposure (:func:`~.output.write_targets`) and ``summary.json``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for e, ch in enumerate(result.choices):
        path = directory / exposure_name(e)
        write_targets(result.problem, ch, path)
        paths.append(path)
    write_text_atomic(
        directory / "summary.json", json.dumps(summary, indent=1, default=_json) + "\n"
    )
    return paths


def _json(value):
    if isinstance(value, np.integer | np.floating):
        return value.item()
    raise TypeError(f"not JSON: {type(value).__name__}")
