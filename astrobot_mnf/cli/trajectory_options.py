"""``run --trajectories FILE.json``: the options and the export step of ``run``."""

from __future__ import annotations

import argparse

from astrobot_mnf.trajectories.simplify import TOLERANCE_DEG


def add_trajectory_options(p: argparse.ArgumentParser) -> None:
    """Add ``--trajectories``, ``--tolerance``, ``--shorten/--no-shorten`` and ``--accel``."""
    p.add_argument(
        "--trajectories",
        metavar="FILE.json",
        help="export per-joint [angle_deg, time_s] points per robot (the SDSS-V controller's "
        "JSON), verified collision-free as executed; also stored in --out",
    )
    add_export_settings(p)


def add_export_settings(p: argparse.ArgumentParser, only_with: str = "") -> None:
    """Add ``--tolerance``, ``--shorten/--no-shorten`` and ``--accel``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The command's parser.
    only_with : str, optional
        The option these settings belong to (``batch``'s ``--trajectories`` flag): the
        defaults are then None, so that a setting given without it can be refused, and
        the help says so.
    """
    said = f"with {only_with}: " if only_with else ""
    p.add_argument(
        "--tolerance",
        type=float,
        default=None if only_with else TOLERANCE_DEG,
        metavar="DEG",
        help=f"{said}largest joint deviation of the exported points from the verified motion "
        f"(default {TOLERANCE_DEG})",
    )
    p.add_argument(
        "--shorten",
        action=argparse.BooleanOptionalAction,
        default=None if only_with else True,
        help=f"{said}re-time and shortcut the plan before export, every change verified "
        "(default on)",
    )
    p.add_argument(
        "--accel",
        type=float,
        default=None,
        metavar="DEG_S2",
        help=f"{said}joint acceleration limit for the exported timing (default: none)",
    )


def check_trajectory_options(args, inputs) -> None:
    """Validate the options and the output path before planning."""
    from astrobot_mnf.cli.outputs import check_output
    from astrobot_mnf.validation import positive

    if not getattr(args, "trajectories", None):
        return
    positive("--tolerance", args.tolerance, strict=False)
    if args.accel is not None:
        positive("--accel", args.accel)
    force = bool(getattr(args, "force", False))
    check_output(args.trajectories, "--trajectories", (".json",), [*inputs, args.out], force)


def export_trajectories(args, result, model):
    """Build, verify and write the trajectories; None without ``--trajectories``.

    A trajectory that fails verification is never written (``report["written"]`` is
    False): the caller reports it and exits 1.
    """
    if not getattr(args, "trajectories", None):
        return None
    from astrobot_mnf import progress
    from astrobot_mnf.cli.outputs import guarded_write
    from astrobot_mnf.trajectories import build_trajectories, write_json

    progress.stage("exporting trajectories to %s", args.trajectories)
    traj = build_trajectories(
        result,
        model,
        tolerance_deg=args.tolerance,
        shorten_motion=args.shorten,
        accel_deg_s2=args.accel,
    )
    traj.report["file"] = str(args.trajectories)
    traj.report["written"] = bool(traj.report["verified"] and traj.report["within_speed_limits"])
    if traj.report["written"]:
        guarded_write(args.trajectories, lambda: write_json(args.trajectories, traj))
    return traj


def executed(result, traj):
    """The outcome the figures draw: the executed motion when trajectories were written."""
    if traj is None or not traj.report["written"]:
        return result
    from astrobot_mnf.trajectories import executed_outcome

    return executed_outcome(result, traj)


def refusal(args, traj) -> str | None:
    """The one-line message for trajectories that failed verification (None if they did not)."""
    if traj is None or traj.report["written"]:
        return None
    r = traj.report
    if not r["within_speed_limits"]:
        return (
            f"{args.trajectories}: not written: a joint of the exported motion is faster than "
            f"its speed limit ({r['timing']['max_speed_fraction']:.4f}x); the plan itself is "
            "verified (--out stores it without the trajectories)"
        )
    accel = f" with --accel {args.accel:g}" if getattr(args, "accel", None) else ""
    return (
        f"{args.trajectories}: not written: the exported motion{accel} is not "
        f"collision-free (min clearance {r['min_clearance_mm']:.4f} mm); the plan itself "
        "is verified (--out stores it without the trajectories)"
    )


def print_trajectory_report(traj) -> None:
    """The text summary's lines about the exported trajectories (none without them)."""
    if traj is None or not traj.report["written"]:
        return
    r = traj.report
    pj = r["points_per_joint"]
    ok = "verified collision-free as executed" if r["verified"] else "NOT verified"
    print(
        f"trajectories {r['file']}: {ok}, min clearance {r['min_clearance_mm']:.4f} mm, "
        f"{pj['median']:.0f} points per joint (median, max {pj['max']}), "
        f"tolerance {r['tolerance_deg']} deg"
    )
    print(
        f"             motion {r['motion_time_s']:.2f} s = {r['ratio']:.3f}x the lower bound "
        f"{r['lower_bound_s']:.2f} s (plan {r['raw_ratio']:.3f}x), "
        f"exported in {r['export_wall_s']:.1f} s"
    )
