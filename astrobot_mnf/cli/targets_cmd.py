"""``astrobot-mnf targets``: random fields and target validation reports."""

from __future__ import annotations

import argparse

from astrobot_mnf.cli.common import print_json, read_layout
from astrobot_mnf.cli.outputs import (
    TARGET_SUFFIXES,
    add_force_option,
    check_output,
    is_targets_file,
)
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout.checks import check_start
from astrobot_mnf.layout.presets import resolve_layout_path
from astrobot_mnf.targets import (
    assign_targets,
    boxed_in_targets,
    check_layout_match,
    load_targets,
    random_targets,
    save_targets,
)


def register(sub) -> None:
    """Add the ``targets`` command group."""
    p = sub.add_parser(
        "targets",
        help="make random target fields, check target files",
        description="Make random target fields and check target files.",
    )
    tsub = p.add_subparsers(dest="targets_command", metavar="ACTION", required=True)
    r = tsub.add_parser(
        "random",
        help="a random collision-free field",
        description="Fiber positions uniform over each robot's patrol area, "
        "collision-free at the targets.",
    )
    r.add_argument("layout", help="layout JSON file or bundled layout name")
    r.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    r.add_argument(
        "--fraction",
        type=float,
        default=1.0,
        help="fraction of robots that get a target (default 1)",
    )
    r.add_argument("-o", "--output", required=True, help="targets file (.json or .csv)")
    add_force_option(r)
    r.set_defaults(func=_random)
    c = tsub.add_parser(
        "check",
        help="validate a targets file against a layout",
        description="Report unknown robots, unreachable targets, targets "
        "outside the joint limits, colliding targets, and targets boxed in by fixed "
        "obstacles (no path to the fold for any motion of the neighbours).",
    )
    c.add_argument("layout", help="layout JSON file or bundled layout name")
    c.add_argument("targets", help="targets file (.json or .csv)")
    c.add_argument("--json", action="store_true", help="print the report as one JSON object")
    add_force_option(c)
    c.set_defaults(func=_check)


def _random(args: argparse.Namespace) -> int:
    # never onto the layout; an existing file only if it is a targets file (or --force)
    check_output(
        args.output,
        "-o",
        TARGET_SUFFIXES,
        [resolve_layout_path(args.layout)],
        args.force,
        replaceable=is_targets_file,
    )
    model = CollisionModel(read_layout(args.layout))
    check_start(model, source=args.layout)
    targets = random_targets(model, args.seed, fraction=args.fraction)
    if not len(targets):
        raise InputError(
            "no robot of this layout can be given a collision-free random target "
            "(check the field radius and the offline robots)",
            args.layout,
        )
    save_targets(targets, args.output)
    print(
        f"wrote {args.output}: {len(targets)} targets for {model.n_robots} robots "
        f"(seed {args.seed})"
    )
    return 0


def _check(args: argparse.Namespace) -> int:
    model = CollisionModel(read_layout(args.layout))
    check_start(model, source=args.layout)
    targets = load_targets(args.targets)
    check_layout_match(targets, model.layout, args.targets, args.force)
    assignment = assign_targets(model, targets)
    report = assignment.report()
    report["boxed_in"] = boxed_in_targets(model, assignment)
    if args.json:
        print_json(report)
        return 0
    print(
        f"{report['given']} targets given, {report['usable']} usable, {report['rejected']} rejected"
    )
    if report["by_reason"]:
        print("  " + ", ".join(f"{n} {reason}" for reason, n in report["by_reason"].items()))
    for prob in report["problems"]:
        extra = f" ({prob['detail']})" if prob["detail"] else ""
        print(f"  robot {prob['robot']}: {prob['reason']}{extra}")
    if report["boxed_in"]:
        print(f"{len(report['boxed_in'])} usable targets are unreachable (planning reports them):")
    for cert in report["boxed_in"]:
        print(f"  robot {cert['robot']}: {cert['detail']}")
    return 0
