"""Trajectories: shorter, simplified, timed, verified and exported motion.

``build_trajectories(outcome)`` turns a planned field into per-joint
``(time, angle)`` knots that the positioner controller takes, after shortening
the motion (:mod:`.shortcut`) and simplifying it within a joint-angle tolerance
(:mod:`.simplify`); the knots are verified collision-free exactly as executed
(:mod:`.sampling`). See ``docs/trajectories.md``.
"""

from astrobot_mnf.trajectories.build import TOLERANCE_DEG, build_trajectories
from astrobot_mnf.trajectories.export import (
    Trajectories,
    read_json,
    read_trajectories,
    write_json,
    write_trajectories,
)
from astrobot_mnf.trajectories.sampling import sample_knots, union_times
from astrobot_mnf.trajectories.shortcut import ShortenConfig, shorten
from astrobot_mnf.trajectories.simplify import rdp, simplify_field
from astrobot_mnf.trajectories.timing import check_timing, lower_bound_s

__all__ = [
    "TOLERANCE_DEG",
    "ShortenConfig",
    "Trajectories",
    "build_trajectories",
    "check_timing",
    "lower_bound_s",
    "rdp",
    "read_json",
    "read_trajectories",
    "sample_knots",
    "shorten",
    "simplify_field",
    "union_times",
    "write_json",
    "write_trajectories",
]
