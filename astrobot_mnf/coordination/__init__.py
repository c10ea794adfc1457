"""Astrobot coordination: MNF/DNF in each robot's joint space, guarded and verified."""

from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.field import (
    FieldResult,
    plan_field,
    plan_transition,
    run_random_field,
)
from astrobot_mnf.coordination.guard import MotionGuard
from astrobot_mnf.coordination.guarded import Descent, descend
from astrobot_mnf.scenes.astrobots import AstrobotScene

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
