"""Checks every planning command makes before the expensive work starts.

Output paths first (:mod:`astrobot_mnf.cli.outputs`), then the layout's start
configuration with the run's buffer (:mod:`astrobot_mnf.layout.checks`), then the
targets: made for this layout (unless ``--force``), and at least one usable.
Each failure is an :class:`~astrobot_mnf.errors.InputError`: one line, exit 2.
"""

from __future__ import annotations

import shutil

from astrobot_mnf.cli.outputs import (
    ANIMATION_SUFFIXES,
    HDF5_SUFFIXES,
    PLOT_SUFFIXES,
    check_output,
    is_animation,
    is_result_file,
)
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout.checks import check_start
from astrobot_mnf.layout.presets import resolve_layout_path
from astrobot_mnf.targets import (
    assign_targets,
    check_layout_match,
    load_targets,
    require_usable,
)


def run_inputs(args) -> list:
    """The input files of a ``run`` command line (layout, targets, start targets or result)."""
    try:
        layout = resolve_layout_path(args.layout)
    except Exception:  # a bad bundled name is reported by the loader, later
        layout = None
    return [layout, args.targets, args.from_targets, getattr(args, "start_from", None)]


def check_run_outputs(args) -> None:
    """``--out``, ``--plot`` and ``--animate`` of ``run``: checked before any planning."""
    force = bool(getattr(args, "force", False))
    inputs = run_inputs(args)
    if args.out:
        check_output(args.out, "--out", HDF5_SUFFIXES, inputs, force, replaceable=is_result_file)
    if args.plot:
        check_output(args.plot, "--plot", PLOT_SUFFIXES, [*inputs, args.out], force)
    if getattr(args, "animate", None):
        check_output(
            args.animate, "--animate", ANIMATION_SUFFIXES, [*inputs, args.out], force,
            replaceable=is_animation,
        )  # fmt: skip
        if args.animate.lower().endswith(".mp4") and shutil.which("ffmpeg") is None:
            raise InputError(
                "--animate: an .mp4 needs ffmpeg on PATH (not found); use .gif or .html"
            )


def check_layout_start(model, layout_spec=None) -> None:
    """The start configuration (fold, offline robots, obstacles, boundary) is collision-free."""
    check_start(model, source=str(layout_spec) if layout_spec else None)


def field_assignment(model, targets, source=None, force=False):
    """Assign ``targets`` to the layout of ``model``, refusing mismatched or empty fields.

    Parameters
    ----------
    model : CollisionModel
    targets : Targets
    source : str, optional
        The targets file (``None`` for a random field).
    force : bool
        Plan a file made for another layout anyway.

    Returns
    -------
    Assignment
        With at least one usable target.

    Raises
    ------
    TargetsError
        Made for another layout (without ``force``), or no usable target.
    """
    check_layout_match(targets, model.layout, source, force)
    assignment = assign_targets(model, targets)
    if source is None and not assignment.n_targets:
        from astrobot_mnf.errors import TargetsError

        raise TargetsError(
            "no usable target: no robot of this layout can be given a collision-free "
            "random target (check the field radius, the buffer and the offline robots)"
        )
    require_usable(assignment, source)
    return assignment


def load_assignment(model, path, force=False):
    """Read a targets file and :func:`field_assignment` it."""
    return field_assignment(model, load_targets(path), str(path), force)
