"""``astrobot-mnf run`` (also ``astrobot-mnf LAYOUT.json``): plan one field."""

from __future__ import annotations

import argparse
import shlex
import sys

from astrobot_mnf.cli.common import print_json, read_layout
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.coordination import RunConfig, plan_field, plan_transition
from astrobot_mnf.targets import assign_targets, load_targets, random_targets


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
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--method", choices=("mnf", "dnf"), default="mnf")
    p.add_argument("--direction", choices=("reverse", "forward"), default="reverse")
    p.add_argument(
        "--association",
        default="total",
        help="MNF association: total, none or a coalition count K (default total)",
    )
    p.add_argument("--speed", type=float, default=30.0, help="joint speed limit, deg/s")
    p.add_argument("--step", type=float, default=1.0, help="largest joint move per step, deg")
    p.add_argument("--max-steps", type=int, default=1500, help="step limit of one descent")
    p.add_argument(
        "--buffer", type=float, default=0.0, help="extra collision buffer on every arm capsule, mm"
    )
    p.add_argument("--out", help="write the result (paths, per-robot status) to this HDF5 file")
    p.add_argument("--plot", help="draw layout, targets, paths and failed robots to this PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_run)


def _config(args) -> RunConfig:
    return RunConfig(
        method=args.method,
        direction=args.direction,
        speed_deg_s=args.speed,
        step_deg=args.step,
        max_steps=args.max_steps,
        association=args.association,
        buffer_mm=args.buffer,
        seed=args.seed,
    )


def _run(args: argparse.Namespace) -> int:
    config = _config(args)  # validate options before any work
    layout = read_layout(args.layout)
    model = CollisionModel(layout, buffer=config.buffer_mm)
    targets = load_targets(args.targets) if args.targets else random_targets(model, args.seed)
    assignment = assign_targets(model, targets)
    if args.from_targets:
        start = assign_targets(model, load_targets(args.from_targets))
        result = plan_transition(model, start, assignment, config)
    else:
        result = plan_field(model, assignment, config)
    if args.out:
        from astrobot_mnf.store.result_file import write_result

        write_result(args.out, layout, config, result, shlex.join(["astrobot-mnf", *sys.argv[1:]]))
    if args.plot:
        from astrobot_mnf.viz.field import field_figure

        field_figure(layout, result, args.plot)
    summary = result.to_summary()
    if args.json:
        print_json(summary)
        return 0
    _print_summary(
        layout,
        summary,
        targets_src=args.targets or f"random (seed {args.seed})",
        out=args.out,
        plot=args.plot,
    )
    return 0


def _print_summary(layout, s: dict, targets_src: str, out, plot) -> None:
    rej = s["rejected_targets"]
    print(f"layout      {layout.name or '?'}: {s['robots']} robots")
    print(
        f"targets     {s['targets']} usable from {targets_src}"
        + (f", {len(rej)} rejected" if rej else "")
    )
    for p in rej[:20]:
        print(f"            robot {p['robot']}: {p['reason']} {p['detail']}".rstrip())
    print(f"complete    {s['completeness']:.2%} ({s['reached']}/{s['targets']} reached)")
    if s["deadlocked"]:
        print(f"failed      {len(s['deadlocked'])} robots:")
        for rid, info in list(s["failures"].items())[:50]:
            print(
                f"            robot {rid}: {info['reason']}, nearest neighbours "
                f"{', '.join(map(str, info['blocking']))}"
            )
    print(f"steps       {s['steps']} ({s['motion_time_s']:.1f} s of motion)")
    print(f"collisions  {s['collisions']} (verified with FCL)")
    print(f"wall time   {s['wall_s']:.2f} s")
    if out:
        print(f"result      {out}")
    if plot:
        print(f"plot        {plot}")
