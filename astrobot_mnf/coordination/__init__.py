"""Coordination: planners that drive agents down their potentials, and their one outcome.

Two planners share one guard protocol (:class:`~astrobot_mnf.coordination.guard.Guard`)
and return one :class:`FieldOutcome`:

- :func:`coordinate` (``gradient.py``): the paper's Algorithm 1 on any scene;
- :func:`plan_field` (``field.py`` over ``guarded.py``): the guarded astrobot descent
  with directions, retries and bounded re-planning.
"""

from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.field import plan_field, plan_transition, run_random_field
from astrobot_mnf.coordination.gradient import CoordinatorConfig, coordinate
from astrobot_mnf.coordination.guard import Guard, MotionGuard, Unguarded
from astrobot_mnf.coordination.guarded import descend
from astrobot_mnf.coordination.outcome import FAILURES, Failure, FieldOutcome

__all__ = [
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
    "run_random_field",
]
