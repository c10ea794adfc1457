"""Astrobot coordination: MNF/DNF in each robot's joint space, guarded and verified."""

from astrobot_mnf.planning.config import RunConfig
from astrobot_mnf.planning.descent import Descent, descend
from astrobot_mnf.planning.field import (
    FieldResult,
    plan_field,
    plan_transition,
    run_random_field,
)
from astrobot_mnf.planning.guard import MotionGuard
from astrobot_mnf.planning.scene import AstrobotScene

__all__ = [
    "AstrobotScene",
    "Descent",
    "FieldResult",
    "MotionGuard",
    "RunConfig",
    "descend",
    "plan_field",
    "plan_transition",
    "run_random_field",
]
