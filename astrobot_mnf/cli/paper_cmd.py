"""``astrobot-mnf paper``: reproduce the seed paper's tables and figures."""

from __future__ import annotations

import json
import sys

from astrobot_mnf.errors import InputError


def _positive_int(name: str, value: int) -> int:
    if value < 1:
        raise InputError(f"--{name}: must be >= 1, got {value}")
    return value


def _seeded_run(args, label: str, options: dict, run, fmt, figure=None) -> int:
    """The shared part of every seeded paper command: check the outputs, run the seeds
    on the pool, draw the figure if asked, print the table (or ``--json``)."""
    from astrobot_mnf import progress
    from astrobot_mnf.cli.outputs import check_output, check_output_dir

    # before any work: a file here would only fail inside a worker, at its write
    check_output_dir(args.out, "--out")
    seeds = _positive_int("seeds", args.seeds)
    workers = _positive_int("workers", args.workers)
    wants_figure = figure is not None and getattr(args, "figure", None) is not None
    if wants_figure:
        # an existing PNG is another run's figure: replaced only with --force
        check_output(args.figure, "--figure", (".png",), force=args.force,
                     replaceable=lambda p: False)  # fmt: skip
    progress.stage("%s: loading the scenarios", label)
    try:
        data = run(seeds, workers, args.out, options)
    finally:
        progress.end_stages()
    if wants_figure:
        figure(data, args.figure)
    sys.stdout.write((json.dumps(data) if args.json else fmt(data)) + "\n")
    return 0


def _table(which: int):
    def run(args) -> int:
        from astrobot_mnf.paper.tables import format_table, run_table

        options = {
            "max_steps": _positive_int("max-steps", args.max_steps),
            "flow_max_steps": _positive_int("flow-max-steps", args.flow_max_steps),
            "ablation_seeds": max(0, args.ablation_seeds),
        }

        def solve(seeds, workers, out, opts):
            return run_table(which, seeds, workers, out, opts)

        return _seeded_run(args, f"table {which}", options, solve, format_table)

    return run


def _sweep(args) -> int:
    from astrobot_mnf.paper.sweep import check_alphas
    from astrobot_mnf.paper.sweep_report import figure, format_sweep
    from astrobot_mnf.paper.tables import run_sweep

    options = {
        "max_steps": _positive_int("max-steps", args.max_steps),
        "alphas": list(check_alphas(args.alphas)),
    }
    return _seeded_run(args, "sweep", options, run_sweep, format_sweep, figure)


def _sensitivity(args) -> int:
    from astrobot_mnf.paper.sensitivity import check_columns, check_gammas
    from astrobot_mnf.paper.sensitivity_report import figure, format_sensitivity
    from astrobot_mnf.paper.tables import run_sensitivity

    options = {
        "max_steps": _positive_int("max-steps", args.max_steps),
        "columns": list(check_columns(args.columns)),
        "gammas": list(check_gammas(args.gammas)),
    }
    return _seeded_run(args, "sensitivity", options, run_sensitivity, format_sensitivity, figure)


def _tune(args) -> int:
    from astrobot_mnf.paper.tables import run_tuning
    from astrobot_mnf.paper.tuning import format_tuning

    options = {"max_steps": _positive_int("max-steps", args.max_steps)}
    return _seeded_run(args, "tuning", options, run_tuning, format_tuning)


def _figures(args) -> int:
    from pathlib import Path

    from astrobot_mnf import progress
    from astrobot_mnf.cli.outputs import check_output, check_output_dir
    from astrobot_mnf.paper.figures import NAMES, make_figures

    check_output_dir(args.output, "-o")
    names = NAMES[:-1] if args.skip_dense else NAMES
    for name in names:  # another run's figures are replaced only with --force
        check_output(str(Path(args.output) / name), "-o", (".png",), force=args.force,
                     replaceable=lambda p: False)  # fmt: skip
    progress.stage("drawing the paper's figures into %s", args.output)
    try:
        paths = make_figures(args.output, dense=not args.skip_dense)
    finally:
        progress.end_stages()
    for p in paths:
        sys.stdout.write(f"{p}\n")
    return 0


def _seeded_parser(sub, name: str, what: str, seeds_help: str = "random scenarios per column"):
    """A seeded paper command's parser with the options every one of them takes (the
    ones :func:`_seeded_run` reads)."""
    p = sub.add_parser(name, help=what)
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument("--seeds", type=int, default=2, help=seeds_help)
    p.add_argument("--workers", type=int, default=1, help="worker processes")
    p.add_argument(
        "--out",
        default="paper-results",
        help="folder of per-seed JSON results; finished seeds are not rerun",
    )
    p.add_argument("--max-steps", type=int, default=4000, help="Algorithm 1 step limit")
    return p


def _figure_options(p, what: str) -> None:
    p.add_argument("--figure", help=what)
    p.add_argument("--force", action="store_true", help="replace an existing --figure")


def register(subparsers) -> None:
    """Add the ``paper`` subcommand (table1, table2, sweep, sensitivity, tune, figures)."""
    parser = subparsers.add_parser("paper", help="reproduce the seed paper's simulations")
    sub = parser.add_subparsers(dest="paper_command", metavar="WHAT", required=True)
    for which in (1, 2):
        p = _seeded_parser(sub, f"table{which}", f"the paper's Table {which}")
        p.add_argument("--flow-max-steps", type=int, default=20000, help="gradient-flow step limit")
        p.add_argument(
            "--ablation-seeds",
            type=int,
            default=3 if which == 1 else 0,
            help="seeds that also run the S_i-resolved alpha (Table 1)",
        )
        p.set_defaults(func=_table(which))
    p = _seeded_parser(sub, "sweep", "Table 1's MNF against alpha (paper's, fixed, solved)")
    p.add_argument(
        "--alphas", type=float, nargs="+", default=[1.01, 2, 5, 8, 16, 64, 256, 1024],
        help="fixed alphas (each > 1) besides the paper's and the per-agent solve",
    )  # fmt: skip
    _figure_options(p, "also draw completeness, contacts and kappa vs alpha (PNG)")
    p.set_defaults(func=_sweep)
    p = _seeded_parser(sub, "sensitivity", "fixed step factor gamma, lambdas, beta, radii")
    p.add_argument("--columns", type=int, nargs="+", default=[0, 1],
                   help="Table 1 columns (0-3)")  # fmt: skip
    p.add_argument(
        "--gammas", type=float, nargs="+", default=[1e-3, 1e-2, 0.1, 1, 10, 100, 1e6],
        help="step factors of the gamma sweep (each > 0; 1e6 = the normalized convention)",
    )  # fmt: skip
    _figure_options(p, "also draw the gamma sweep and the variations (PNG)")
    p.set_defaults(func=_sensitivity)
    p = _seeded_parser(sub, "tune", "both methods' 9 candidate settings on tuning seeds 900+",
                       seeds_help="tuning scenarios per column")  # fmt: skip
    p.set_defaults(func=_tune)
    p = sub.add_parser("figures", help="both methods' trajectories and potentials, a dense scene")
    p.add_argument("-o", "--output", required=True, help="output directory")
    p.add_argument(
        "--skip-dense", action="store_true", help="only the 6-agent figures (skip the dense scene)"
    )
    p.add_argument("--force", action="store_true", help="replace existing figures")
    p.set_defaults(func=_figures)
