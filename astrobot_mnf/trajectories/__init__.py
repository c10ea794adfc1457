"""Trajectories: shorter, simplified, timed, verified and exported motion.

``build_trajectories(outcome)`` turns a planned field into per-joint
``(time, angle)`` knots that the positioner controller takes, after shortening
the motion (:mod:`.shortcut`) and simplifying it within a joint-angle tolerance
(:mod:`.simplify`); the knots are verified collision-free exactly as executed
(:mod:`.sampling`). See ``docs/trajectories.md``.
"""

from importlib import import_module

#: public name -> submodule that defines it (imported on first use, so the CLI can
#: read ``TOLERANCE_DEG`` without loading the shortening and verification code)
_NAMES = {
    "TOLERANCE_DEG": "simplify",
    "build_trajectories": "build",
    "Trajectories": "export",
    "executed_outcome": "executed",
    "executed_paths": "executed",
    "read_json": "export",
    "read_trajectories": "export",
    "write_json": "export",
    "write_trajectories": "export",
    "sample_knots": "sampling",
    "union_times": "sampling",
    "ShortenConfig": "shortcut",
    "shorten": "shortcut",
    "rdp": "simplify",
    "simplify_field": "simplify",
    "check_timing": "timing",
    "lower_bound_s": "timing",
}

__all__ = [
    "TOLERANCE_DEG",
    "ShortenConfig",
    "Trajectories",
    "build_trajectories",
    "check_timing",
    "executed_outcome",
    "executed_paths",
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


def __getattr__(name: str):
    if name in _NAMES:
        value = getattr(import_module(f"{__name__}.{_NAMES[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
