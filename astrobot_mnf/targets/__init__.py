"""Targets: files (JSON, CSV), matching to a layout with a report, random fields."""

from astrobot_mnf.targets.assign import (
    REASONS,
    Assignment,
    TargetProblem,
    assign_targets,
    boxed_in_targets,
    check_layout_match,
    require_usable,
    summarize_rejections,
)
from astrobot_mnf.targets.io import Targets, load_targets, parse_csv, parse_json, save_targets
from astrobot_mnf.targets.random import random_targets

__all__ = [
    "Targets",
    "load_targets",
    "save_targets",
    "parse_csv",
    "parse_json",
    "Assignment",
    "TargetProblem",
    "assign_targets",
    "boxed_in_targets",
    "check_layout_match",
    "require_usable",
    "summarize_rejections",
    "REASONS",
    "random_targets",
]
