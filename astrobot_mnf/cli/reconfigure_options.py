"""``run --direct`` and ``run --start-from RESULT --at-time T --stalled IDS``.

Direct reconfiguration (field A to field B without folding, compared with the
A -> fold -> B plan) and recovery from stalled robots; the planning lives in
``coordination.reconfigure`` and ``coordination.recovery``.
"""

from __future__ import annotations

import math

from astrobot_mnf.errors import InputError


def add_reconfigure_options(p) -> None:
    """Add ``--direct``, ``--start-from``, ``--at-time`` and ``--stalled`` to ``run``."""
    p.add_argument(
        "--direct",
        action="store_true",
        help="with --from-targets: move from field A to field B without folding "
        "(reports the A -> fold -> B plan's motion time beside it)",
    )
    p.add_argument(
        "--start-from",
        metavar="RESULT",
        help="recovery: re-plan from a result file's configuration at --at-time",
    )
    p.add_argument(
        "--at-time",
        type=float,
        default=None,
        metavar="T",
        help="with --start-from: seconds into its motion (default: its end)",
    )
    p.add_argument(
        "--stalled",
        default="",
        metavar="IDS",
        help="with --start-from: comma-separated ids of robots that stopped at --at-time",
    )


def check_reconfigure_options(args) -> None:
    """Refuse option combinations that mean nothing, before any work."""
    if args.direct and not args.from_targets:
        raise InputError("--direct: needs --from-targets (the field to start from)")
    if args.start_from is None:
        for flag, given in (("--at-time", args.at_time is not None), ("--stalled", args.stalled)):
            if given:
                raise InputError(f"{flag}: needs --start-from (the executed plan)")
        return
    if args.from_targets:
        raise InputError("--start-from: the start is the result file's; drop --from-targets")
    if args.at_time is not None and (not math.isfinite(args.at_time) or args.at_time < 0):
        raise InputError(f"--at-time: must be a number of seconds >= 0, got {args.at_time!r}")
    stalled_ids(args)


def stalled_ids(args) -> list[int]:
    """The ids of ``--stalled`` (``52,790``)."""
    out = []
    for part in str(args.stalled).split(","):
        if not part.strip():
            continue
        try:
            out.append(int(part))
        except ValueError:
            raise InputError(f"--stalled: expected robot ids like 52,790, got {part!r}") from None
    return out


def recover(args, config):
    """``--start-from``: the recovery plan and the collision model it was planned on."""
    from astrobot_mnf.cli.common import read_layout
    from astrobot_mnf.collision import CollisionModel
    from astrobot_mnf.coordination.recovery import plan_recovery
    from astrobot_mnf.store.result_file import read_outcome
    from astrobot_mnf.targets import load_targets

    prev = read_outcome(args.start_from)
    if args.layout is not None:
        layout = read_layout(args.layout)
        if prev.robot_ids.tolist() != layout.arrays.ids.tolist():
            raise InputError(f"--start-from: {args.start_from} was planned on another layout")
        prev.layout = layout
    elif prev.layout is None:
        raise InputError(f"--start-from: {args.start_from} holds no layout; name the layout")
    targets = load_targets(args.targets) if args.targets else None
    result = plan_recovery(prev, stalled_ids(args), args.at_time, targets, config)
    return result, result.layout, CollisionModel(result.layout, buffer=config.buffer_mm)


def plan_direct_transition(model, start, goal, config):
    """``--direct``: plan A -> B directly, and A -> fold -> B to compare with."""
    from astrobot_mnf.coordination import plan_transition
    from astrobot_mnf.coordination.reconfigure import plan_direct

    result = plan_direct(model, start.angles, goal, config)
    via = plan_transition(model, start, goal, config)
    result.strategy["via_fold"] = {
        "motion_time_s": float(via.motion_time_s),
        "completeness": via.summary()["completeness"],
        "collisions": int(via.collisions),
    }
    return result


def add_lower_bound(result, config) -> None:
    """Put the motion-time lower bound of a direct plan into its strategy."""
    from astrobot_mnf.trajectories.timing import lower_bound_s

    if result.strategy.get("route") == "direct":
        lb = lower_bound_s(result.paths[0], result.target_angles, config.speed_deg_s)
        result.strategy["lower_bound_s"] = lb


def print_reconfigure_report(summary: dict) -> None:
    """The lines a direct or a recovery plan adds to ``run``'s report."""
    s = summary["strategy"]
    if s.get("route") != "direct":
        return
    line = f"route       direct ({s['round']} waypoints): {summary['motion_time_s']:.1f} s"
    via = s.get("via_fold")
    if via:
        ratio = summary["motion_time_s"] / via["motion_time_s"] if via["motion_time_s"] else 0
        line += f"; via fold {via['motion_time_s']:.1f} s ({ratio:.2f}x)"
    print(f"{line}; lower bound {s['lower_bound_s']:.1f} s")
    if "stalled" in s:
        ids = ", ".join(map(str, s["stalled"])) or "none"
        print(
            f"stalled     {ids} at t = {s['at_time_s']:.2f} s; "
            f"{summary['reached']} of the {s['targets_before']} targets before still reached"
        )
