"""``astrobot-mnf run`` (also ``astrobot-mnf LAYOUT.json``): plan one field."""

from __future__ import annotations

import argparse
import shlex
import sys

from astrobot_mnf.cli.common import count, print_json, read_layout
from astrobot_mnf.cli.outputs import add_force_option
from astrobot_mnf.cli.reconfigure_options import (
    add_lower_bound,
    add_reconfigure_options,
    check_reconfigure_options,
    plan_direct_transition,
    print_reconfigure_report,
    recover,
)
from astrobot_mnf.cli.trajectory_options import (
    add_trajectory_options,
    check_trajectory_options,
    executed,
    export_trajectories,
    print_trajectory_report,
    refusal,
)
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.coordination import RunConfig, plan_field, plan_transition
from astrobot_mnf.targets import (
    assign_targets,
    load_targets,
    random_targets,
    summarize_rejections,
)


def register(sub) -> None:
    """Add the ``run`` command."""
    p = sub.add_parser(
        "run",
        help="plan collision-free moves for one field (the main job)",
        description="Plan collision-free moves that bring every robot of a layout from the "
        "fold onto its target, verify them with FCL and report which robots fail "
        "and why. Without --targets a random field is drawn from --seed.",
    )
    p.add_argument(
        "layout",
        nargs="?",
        default=None,
        help="layout JSON file or bundled layout name (default: sdss-v-like)",
    )
    p.add_argument("--targets", help="targets file (.json or .csv); default: a random field")
    p.add_argument(
        "--from-targets",
        metavar="FILE",
        help="field-to-field: start from the targets of FILE (A -> fold -> B)",
    )
    d = RunConfig()
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="field seed: draws the random targets and seeds the planner's escapes, so "
        "'run --seed S' plans exactly the batch field whose seed is S (default 0)",
    )
    # the named options are shortcuts for the RunConfig settings of the same meaning;
    # their defaults are None so that RunConfig alone holds the defaults
    shortcuts = (
        ("--method", "method", str, "potential: mnf or dnf"),
        ("--direction", "direction", str, "reverse (targets -> fold, played back) or forward"),
        ("--association", "association", str, "MNF association: total, none or a count K"),
        ("--speed", "speed_deg_s", float, "joint speed limit, deg/s"),
        ("--step", "step_deg", float, "largest joint move per step, deg"),
        ("--max-steps", "max_steps", int, "step limit of one descent"),
        ("--buffer", "buffer_mm", float, "extra collision buffer on every arm capsule, mm"),
    )
    for flag, name, kind, text in shortcuts:
        p.add_argument(
            flag, dest=name, type=kind, default=None, help=f"{text} (default {getattr(d, name)})"
        )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="any other RunConfig setting (repeatable; see docs/run.md for the list)",
    )
    p.add_argument("--out", help="write the result (paths, per-robot status) to this HDF5 file")
    p.add_argument("--plot", help="draw layout, targets, paths and failed robots to this PNG")
    p.add_argument(
        "--animate",
        metavar="FILE",
        help="animate the planned motion: .gif, .html (self-contained) or .mp4 (needs ffmpeg)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_force_option(p)
    add_trajectory_options(p)
    add_reconfigure_options(p)
    p.set_defaults(func=_run)


SHORTCUTS = ("method", "direction", "association", "speed_deg_s", "step_deg", "max_steps")


def _config(args) -> RunConfig:
    from astrobot_mnf.coordination.settings import parse_assignment

    values = {}
    for spec in args.set:
        name, (value,) = parse_assignment(spec, many=False)
        values[name] = value
    for name in (*SHORTCUTS, "buffer_mm"):
        if getattr(args, name) is not None:
            values[name] = getattr(args, name)
    return RunConfig.from_dict({**values, "seed": args.seed})


def _run(args: argparse.Namespace) -> int:
    from astrobot_mnf import progress

    try:
        return _run_field(args)
    finally:  # an error ends the stages too: no stale stage line after the message
        progress.end_stages()


def _run_field(args: argparse.Namespace) -> int:
    from astrobot_mnf import progress
    from astrobot_mnf.cli import preflight
    from astrobot_mnf.cli.outputs import guarded_write

    config = _config(args)  # validate options before any work
    check_reconfigure_options(args)
    preflight.check_run_outputs(args)  # before planning, not after it
    check_trajectory_options(args, preflight.run_inputs(args))
    if args.start_from:
        progress.stage("re-planning from %s", args.start_from)
        result, layout, model = recover(args, config)
    else:
        layout, model, result = _plan(args, config)
    add_lower_bound(result, config)
    traj = export_trajectories(args, result, model)
    refused = refusal(args, traj)
    shown = executed(result, traj)  # figures show what the hardware executes
    if args.out:
        from astrobot_mnf.store.result_file import write_result

        progress.stage("writing %s", args.out)
        command = shlex.join(["astrobot-mnf", *sys.argv[1:]])
        guarded_write(
            args.out,
            lambda: write_result(
                args.out, layout, config, result, command, None if refused else traj
            ),
        )
    if args.plot:
        from astrobot_mnf.viz.field import field_figure

        progress.stage("drawing %s", args.plot)
        guarded_write(args.plot, lambda: field_figure(layout, shown, args.plot))
    if args.animate:
        from astrobot_mnf.viz.animate import animate

        progress.stage("animating %s", args.animate)
        guarded_write(args.animate, lambda: animate(layout, shown, args.animate))
    progress.end_stages()
    summary = result.summary()
    if traj is not None:
        summary["trajectories"] = traj.report
    if args.json:
        print_json(summary)
        return _refused(refused)
    _print_summary(
        layout,
        summary,
        targets_src=args.targets
        or (f"{args.start_from}" if args.start_from else f"random (seed {args.seed})"),
        out=args.out,
        plot=args.plot,
    )
    print_reconfigure_report(summary)
    print_trajectory_report(traj)
    return _refused(refused)


def _plan(args, config):
    """Layout, collision model and plan of a field (from the fold or from field A)."""
    from astrobot_mnf import progress
    from astrobot_mnf.cli import preflight

    force = bool(getattr(args, "force", False))
    progress.stage("validating the layout")
    layout = read_layout(args.layout)
    model = CollisionModel(layout, buffer=config.buffer_mm)
    preflight.check_layout_start(model, args.layout)
    progress.stage("validating the targets")
    if args.targets:
        assignment = preflight.load_assignment(model, args.targets, force)
    else:
        assignment = preflight.field_assignment(model, random_targets(model, args.seed))
    if not args.from_targets:
        return layout, model, plan_field(model, assignment, config)
    start = assign_targets(model, load_targets(args.from_targets))
    if args.direct:
        return layout, model, plan_direct_transition(model, start, assignment, config)
    return layout, model, plan_transition(model, start, assignment, config)


def _refused(message) -> int:
    # an unverified trajectory is never a result: say so on stderr, exit 1
    if message is None:
        return 0
    print(f"astrobot-mnf: {message}", file=sys.stderr)
    return 1


def _print_summary(layout, s: dict, targets_src: str, out, plot) -> None:
    rej = s["rejected_targets"]
    print(f"layout      {layout.name or '?'}: {s['robots']} robots")
    print(f"targets     {s['targets']} usable from {targets_src}")
    if rej:  # counts per reason and the first ids; 'targets check' lists them all
        print(f"            {summarize_rejections(rej)}")
    done = f"{s['completeness']:.2%}" if s["completeness"] is not None else "n/a"
    print(f"complete    {done} ({s['reached']}/{s['targets']} reached)")
    if s["failed"]:
        print(f"failed      {count(len(s['failed']), 'robot')}:")
        for rid, info in list(s["failures"].items())[:50]:
            by = f", blocked by {', '.join(map(str, info['blocking']))}" if info["blocking"] else ""
            if "certificate" in info:  # proven: say by what, not who stood near
                cert = info["certificate"]
                by = (
                    f": boxed in by {', '.join(cert['obstacles'])}, no path to the fold "
                    f"(proven on a {cert['resolution_deg']:g} deg lattice)"
                )
            print(f"            robot {rid}: {info['reason']}{by}")
    local = s.get("strategy", {}).get("local")
    if local:
        print(
            f"local       {s['local_solved']} solved locally, {s['n_unreachable']} proven "
            f"unreachable, {len(local['still_failing'])} still failing "
            f"({s['local_wall_s']:.2f} s)"
        )
    print(f"steps       {s['steps']} ({s['motion_time_s']:.1f} s of motion)")
    print(f"collisions  {s['collisions']} (verified with FCL)")
    print(f"wall time   {s['wall_s']:.2f} s")
    if out:
        print(f"result      {out}")
    if plot:
        print(f"plot        {plot}")
