"""Target assignment: from a catalog of one pointing to a planned robot assignment.

>>> import astrobot_mnf.assignment as asn
>>> from astrobot_mnf.collision import CollisionModel
>>> from astrobot_mnf.layout import preset_layout
>>> model = CollisionModel(preset_layout("demo-19"))
>>> catalog = asn.random_catalog(model.layout, 60, seed=1)
>>> result = asn.assign_catalog(model, catalog, asn.AssignConfig(plan=False))
>>> s = result.summary()
>>> s["assigned"] <= s["robots"] and s["weight"] <= s["weight_upper_bound"] + 1e-9
True
"""

from astrobot_mnf.assignment.assign import (
    IDLE_REASONS,
    AssignConfig,
    AssignResult,
    assign_catalog,
    idle_reasons,
)
from astrobot_mnf.assignment.candidates import Candidates, find_candidates
from astrobot_mnf.assignment.catalog import Catalog, CatalogError, random_catalog
from astrobot_mnf.assignment.catalog_io import (
    load_catalog,
    parse_catalog_csv,
    parse_catalog_json,
    save_catalog,
)
from astrobot_mnf.assignment.exact import solve_exact
from astrobot_mnf.assignment.greedy import fill_choice, solve_greedy
from astrobot_mnf.assignment.ilp import Solution, solve_ilp
from astrobot_mnf.assignment.output import target_rows, to_targets, write_targets
from astrobot_mnf.assignment.problem import Problem, build_problem, violations
from astrobot_mnf.assignment.sky import project_catalog
from astrobot_mnf.assignment.survey import CalibrationError
from astrobot_mnf.assignment.survey_model import Requirements
from astrobot_mnf.assignment.survey_run import SurveyResult, assign_survey

__all__ = [
    "IDLE_REASONS",
    "AssignConfig",
    "AssignResult",
    "CalibrationError",
    "Candidates",
    "Catalog",
    "CatalogError",
    "Problem",
    "Requirements",
    "Solution",
    "SurveyResult",
    "assign_catalog",
    "assign_survey",
    "build_problem",
    "fill_choice",
    "find_candidates",
    "idle_reasons",
    "load_catalog",
    "parse_catalog_csv",
    "parse_catalog_json",
    "project_catalog",
    "random_catalog",
    "save_catalog",
    "solve_exact",
    "solve_greedy",
    "solve_ilp",
    "target_rows",
    "to_targets",
    "violations",
    "write_targets",
]
