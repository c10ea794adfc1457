"""``astrobot-mnf assign-batch``: assignment statistics over many random catalogs."""

from __future__ import annotations

import argparse

from astrobot_mnf.errors import InputError

DEFAULT_DENSITIES = "0.2,0.5,1,2,5,10"


def register(sub) -> None:
    """Add the ``assign-batch`` command."""
    p = sub.add_parser(
        "assign-batch",
        help="assignment statistics over many random catalogs (density x method)",
        description="For every catalog density (targets per robot), method and field "
        "seed: draw a uniform random catalog (weights 1-3) from the seed, assign it as "
        "'astrobot-mnf assign' does (solve, plan, re-assign until the plan is complete) "
        "and store the result in one batch HDF5 file. The ILP and greedy jobs of one "
        "seed and density solve the same catalog. Rerunning the same command resumes. "
        "'astrobot-mnf report FILE' draws assigned fraction, weight and gap versus density.",
    )
    p.add_argument("layout", help="layout JSON file or bundled layout name")
    p.add_argument("-o", "--out", required=True, help="batch HDF5 file (resumed if it exists)")
    p.add_argument(
        "--densities",
        default=DEFAULT_DENSITIES,
        metavar="D1,D2,...",
        help=f"catalog targets per robot, each > 0 (default {DEFAULT_DENSITIES})",
    )
    p.add_argument(
        "--methods", default="ilp,greedy", metavar="M1,M2", help="ilp and/or greedy (default both)"
    )
    p.add_argument(
        "--fields", type=int, default=3, help="catalogs per density and method (default 3)"
    )
    p.add_argument("--seed", type=int, default=0, help="batch seed (default 0)")
    from astrobot_mnf.cli.assign_cmd import add_solve_options
    from astrobot_mnf.cli.batch_cmd import add_engine_options

    add_solve_options(p)
    add_engine_options(p)
    p.set_defaults(func=_assign_batch)


def _list(text: str, option: str, convert) -> tuple:
    parts = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in parts):
        raise InputError(f"{option}: expected a comma-separated list, got {text!r}")
    try:
        values = tuple(convert(t) for t in parts)
    except ValueError:
        raise InputError(f"{option}: not a number in {text!r}") from None
    if len(set(values)) != len(values):
        raise InputError(f"{option}: repeated value in {text!r}")
    return values


def _assign_batch(args: argparse.Namespace) -> int:
    from astrobot_mnf.assignment.batch_job import make_spec
    from astrobot_mnf.cli.batch_cmd import run_spec
    from astrobot_mnf.cli.common import read_layout
    from astrobot_mnf.layout.presets import resolve_layout_path

    densities = _list(args.densities, "--densities", float)
    methods = _list(args.methods, "--methods", str)
    spec = make_spec(
        read_layout(args.layout),
        densities,
        methods,
        args.fields,
        args.seed,
        time_limit_s=args.time_limit,
        max_rounds=args.max_rounds,
        plan=not args.no_plan,
    )
    return run_spec(spec, args, [resolve_layout_path(args.layout)])
