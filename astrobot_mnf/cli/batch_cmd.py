"""``astrobot-mnf batch``: many fields and sweeps into one resumable HDF5 file."""

from __future__ import annotations

import argparse
import shlex
import sys

from astrobot_mnf.batch import BatchSpec, parse_assignment, run_batch
from astrobot_mnf.batch.jobs import target_files
from astrobot_mnf.cli.common import resolve_layout_path
from astrobot_mnf.cli.outputs import HDF5_SUFFIXES, add_force_option, check_output
from astrobot_mnf.coordination.config import METHODS, RunConfig
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import layout_to_dict, load_layout


def register(sub) -> None:
    """Add the ``batch`` command."""
    p = sub.add_parser(
        "batch",
        help="plan many fields (random or given) and parameter sweeps",
        description="Plan N fields per parameter combination and store every field in one "
        "HDF5 file. Rerunning the same command resumes: finished fields are "
        "kept and skipped.",
    )
    p.add_argument("layout", help="layout JSON file or bundled layout name")
    p.add_argument(
        "--fields",
        type=int,
        default=None,
        help="fields per parameter combination (default: all --targets-dir files)",
    )
    p.add_argument("--seed", type=int, default=0, help="batch seed (default 0)")
    p.add_argument(
        "--targets-dir",
        default=None,
        help="plan the .json/.csv target files of DIR (sorted) instead of random fields",
    )
    p.add_argument("--method", choices=METHODS, default=None, help="potential (default mnf)")
    p.add_argument(
        "--set",
        dest="settings",
        action="append",
        default=[],
        metavar="NAME=V",
        help="fixed RunConfig setting, repeatable (e.g. --set max_steps=800)",
    )
    p.add_argument(
        "--sweep",
        action="append",
        default=[],
        metavar="NAME=V1,V2,...",
        help="swept RunConfig setting, repeatable; the cartesian product runs "
        "on the same field seeds",
    )
    p.add_argument("--out", required=True, help="batch HDF5 file (resumed if it exists)")
    add_engine_options(p)
    p.add_argument(
        "--keep-paths", action="store_true", help="store every field's joint paths (compressed)"
    )
    add_force_option(p)
    p.set_defaults(func=_batch)


def add_engine_options(p) -> None:
    """``--workers``, ``--scheduler`` and ``--quiet`` (``batch`` and ``assign-batch``)."""
    p.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: the core count)"
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS|local",
        help="Dask scheduler tcp://HOST:PORT, or 'local' for a LocalCluster "
        "(default: a local process pool)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no final line")


def spec_from_args(args: argparse.Namespace) -> BatchSpec:
    """Build and validate the :class:`BatchSpec` an argument namespace describes."""
    path = resolve_layout_path(args.layout)
    if not path.exists():
        raise InputError(f"{args.layout}: layout file not found")
    layout = load_layout(path)
    config = RunConfig().to_dict()
    if args.method:
        config["method"] = args.method
    for s in args.settings:
        name, (value,) = parse_assignment(s, many=False)
        config[name] = value
    sweep = tuple((n, tuple(v)) for n, v in (parse_assignment(s, many=True) for s in args.sweep))
    targets = tuple(target_files(args.targets_dir)) if args.targets_dir else ()
    fields = args.fields
    if fields is None:
        if not targets:
            raise InputError("--fields: required without --targets-dir")
        fields = len(targets)
    return BatchSpec(
        layout=layout_to_dict(layout),
        fields=fields,
        seed=args.seed,
        config=RunConfig.from_dict(config).to_dict(),
        sweep=sweep,
        targets=targets[:fields],
        keep_paths=args.keep_paths,
    )


def _batch(args: argparse.Namespace) -> int:
    spec = spec_from_args(args)
    return run_spec(spec, args, [resolve_layout_path(args.layout), *spec.targets])


def run_spec(spec: BatchSpec, args: argparse.Namespace, inputs: list) -> int:
    """Run (or resume) ``spec`` into ``args.out`` with the engine options of ``args``.

    ``args`` carries ``out``, ``workers``, ``scheduler``, ``quiet`` and ``force``;
    ``inputs`` are the command's input files (never overwritten). Shared by
    ``batch`` and ``assign-batch``.
    """
    from astrobot_mnf import progress
    from astrobot_mnf.batch.runner import Terminated

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers: must be >= 1, got {args.workers}")
    # a non-batch file is refused by the writer, with or without --force
    check_output(args.out, "--out", HDF5_SUFFIXES, inputs)
    try:
        outcome = run_batch(
            spec,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            quiet=args.quiet,
            command_line=shlex.join(["astrobot-mnf", *sys.argv[1:]]),
            force=getattr(args, "force", False),
        )
    except Terminated:
        sys.stderr.write(f"astrobot-mnf: terminated; {args.out} keeps the finished fields\n")
        return 143
    finally:
        progress.end_stages()
    if not args.quiet:
        print(
            f"{args.out}: {outcome.skipped + outcome.planned}/{outcome.total} fields "
            f"({outcome.skipped} already done, {outcome.planned} planned in "
            f"{outcome.wall_s:.1f} s, {outcome.fields_per_minute:.1f} fields/min)"
        )
    return 0
