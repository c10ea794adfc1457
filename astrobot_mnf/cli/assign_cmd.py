"""``astrobot-mnf assign``: choose which robot observes which catalog target, and plan it."""

from __future__ import annotations

import argparse

from astrobot_mnf.cli.assign_survey import (
    add_survey_options,
    check_plan_dir,
    is_survey,
    on_focal_plane,
    requirements,
    run_survey,
)
from astrobot_mnf.cli.outputs import (
    PLOT_SUFFIXES,
    TARGET_SUFFIXES,
    add_force_option,
    check_output,
    is_targets_file,
)
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout.presets import resolve_layout_path


def register(sub) -> None:
    """Add the ``assign`` command."""
    p = sub.add_parser(
        "assign",
        help="assign catalog targets to robots (ILP or greedy) and plan the assignment",
        description="Choose, for the targets of one pointing, which robot observes which "
        "target: maximal total weight, one target per robot and robot per target, no "
        "collision at the targets. The choice is then planned; robots that fail are "
        "re-assigned until the plan is complete. Writes an ordinary targets file with "
        "a catalog_id column.",
    )
    p.add_argument("layout", help="layout JSON file or bundled layout name")
    p.add_argument(
        "catalog",
        help="catalog CSV (id,x,y or id,ra,dec[,weight][,fiber][,type][,priority][,visits]) "
        "or JSON",
    )
    p.add_argument(
        "-o",
        "--output",
        required=True,
        help="targets file to write (.csv or .json); with --exposures K > 1 a directory "
        "(one targets file per exposure and summary.json)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--plot", metavar="PNG", help="draw the assignment to this PNG")
    p.add_argument("--method", choices=("ilp", "greedy"), default="ilp")
    p.add_argument("--seed", type=int, default=0, help="planner seed (default 0)")
    add_solve_options(p)
    add_survey_options(p)
    add_force_option(p)
    p.set_defaults(func=_assign)


def _check_outputs(args) -> None:
    """``-o`` and ``--plot`` before any work: never an input, the right suffix, and an
    existing ``-o`` replaced only when it is a targets file (else ``--force``)."""
    inputs = [resolve_layout_path(args.layout), args.catalog]
    if args.exposures > 1:
        check_plan_dir(args, inputs)
        return
    check_output(
        args.output, "-o", TARGET_SUFFIXES, inputs, args.force, replaceable=is_targets_file
    )
    if args.plot:
        check_output(args.plot, "--plot", PLOT_SUFFIXES, [*inputs, args.output], args.force)


def add_solve_options(p) -> None:
    """``--time-limit``, ``--max-rounds``, ``--no-plan`` (``assign`` and ``assign-batch``)."""
    p.add_argument(
        "--time-limit", type=float, default=10.0, help="ILP time limit per solve, s (default 10)"
    )
    p.add_argument(
        "--max-rounds", type=int, default=4, help="plans before giving up what failed (default 4)"
    )
    p.add_argument("--no-plan", action="store_true", help="assign only: skip the plannability loop")


def _assign(args: argparse.Namespace) -> int:
    from astrobot_mnf.assignment import AssignConfig, assign_catalog, load_catalog, write_targets
    from astrobot_mnf.cli.common import count, finite_json, number_or_na, print_json, read_layout
    from astrobot_mnf.collision import CollisionModel
    from astrobot_mnf.coordination import RunConfig

    config = AssignConfig(
        method=args.method,
        time_limit_s=args.time_limit,
        max_rounds=args.max_rounds,
        plan=not args.no_plan,
    )
    run_config = RunConfig(seed=args.seed)
    req = requirements(args)
    _check_outputs(args)
    layout = read_layout(args.layout)
    catalog = load_catalog(args.catalog)
    if len(catalog) == 0:  # nothing to assign: bad input, not "planned nan%"
        raise InputError("the catalog has no targets; nothing to assign", args.catalog)
    catalog = on_focal_plane(args, catalog, layout)
    model = CollisionModel(layout)
    if is_survey(catalog, req):
        return run_survey(args, model, catalog, req, config, run_config)
    result = assign_catalog(model, catalog, config, run_config)
    write_targets(result.problem, result.choice, args.output)
    if args.plot:
        from astrobot_mnf.assignment.plot import assignment_figure

        assignment_figure(result, args.plot)
    s = result.summary()
    s["output"] = args.output
    if args.json:
        print_json(finite_json(s))  # JSON has no inf / NaN: an undefined value is null
        return 0
    comp = s["planned_completeness"]
    print(f"layout      {layout.name or '?'}: {s['robots']} robots")
    print(f"catalog     {s['catalog']} targets, {s['reachable']} reachable")
    print(
        f"assigned    {s['assigned']} (weight {number_or_na(s['weight'], 'g')}, upper bound "
        f"{number_or_na(s['weight_upper_bound'], '.6g')}, "
        f"gap {number_or_na(s['gap'], '.2%')} to the "
        f"{_bound_name(s['method'])}, {s['method']}: {s['status']})"
    )
    if s["planned"]:
        print(
            f"planned     {number_or_na(comp, '.2%')} in {s['rounds']} round(s), "
            f"{s['collisions']} collisions, {len(s['given_up'])} target(s) given up"
        )
    idle = ", ".join(f"{k} {v}" for k, v in s["idle"].items()) or "none"
    print(f"idle        {count(len(s['idle_robots']), 'robot')} ({idle})")
    print(f"wall time   {s['wall_s']:.2f} s")
    print(f"targets     {args.output}")
    if args.plot:
        print(f"plot        {args.plot}")
    return 0


def _bound_name(method: str) -> str:
    """What the upper bound of the ``assigned`` line is: greedy's is its own LP relaxation's
    (not tight, so greedy shows a gap even where it is optimal), the ILP's the solver's."""
    return "LP bound" if method == "greedy" else "proven bound"
