"""Coordination: planners that drive agents down their potentials, and their one outcome.

One interface (:mod:`~astrobot_mnf.coordination.planner`): a :class:`Problem` (start,
goal, active agents) goes in, a :class:`FieldOutcome` with a :class:`Failure` per
missed agent comes out. Its planners:

- :class:`GuardedDescent` (``guarded.py``): the guarded astrobot descent;
- :class:`Algorithm1` (``gradient.py``, :func:`coordinate`): the paper's Algorithm 1 on
  any scene;
- ``astrobot_mnf.paper.flow.GradientFlow``: the paper's continuous gradient flow.

:func:`plan_field` (``field.py``) composes :class:`GuardedDescent` into the field
planner: retries, bounded re-planning, fold to target or the reverse.
"""

from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.field import (
    field_stance,
    plan_field,
    plan_transition,
    run_random_field,
)
from astrobot_mnf.coordination.gradient import Algorithm1, CoordinatorConfig, coordinate
from astrobot_mnf.coordination.guard import Guard, MotionGuard, Unguarded
from astrobot_mnf.coordination.guarded import GuardedDescent, descend
from astrobot_mnf.coordination.outcome import FAILURES, Failure, FieldOutcome
from astrobot_mnf.coordination.planner import Planner, Problem

__all__ = [
    "Algorithm1",
    "GuardedDescent",
    "Planner",
    "Problem",
    "FAILURES",
    "Failure",
    "CoordinatorConfig",
    "FieldOutcome",
    "Guard",
    "MotionGuard",
    "RunConfig",
    "Unguarded",
    "coordinate",
    "descend",
    "plan_field",
    "plan_transition",
    "field_stance",
    "run_random_field",
]
