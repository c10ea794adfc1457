"""``astrobot-mnf batch``: many fields and sweeps into one resumable HDF5 file."""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys

from astrobot_mnf.batch import BatchSpec, parse_assignment, run_batch
from astrobot_mnf.batch.jobs import target_files
from astrobot_mnf.cli.common import print_json, resolve_layout_path
from astrobot_mnf.cli.outputs import HDF5_SUFFIXES, add_force_option, check_output
from astrobot_mnf.coordination.config import METHODS, RunConfig
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import layout_to_dict, load_layout
from astrobot_mnf.store.batch_check import MAX_JOBS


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
        "--transitions",
        action="store_true",
        help="each job is a pair of random fields A, B: plan A -> B directly and "
        "A -> fold -> B (direct vs via-fold motion time in the summary and the report)",
    )
    p.add_argument(
        "--keep-paths", action="store_true", help="store every field's joint paths (compressed)"
    )
    add_export_options(p)
    add_force_option(p)
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object on stdout: the run's counts and the batch file's "
        "summary columns (one entry per finished field)",
    )
    p.set_defaults(func=_batch)


def batch_json(out, outcome) -> dict:
    """The object ``batch --json`` prints: this call's counts and ``load_batch(out).summary()``.

    Columns become lists; NaN becomes ``null`` (the output is strict JSON).
    """
    from astrobot_mnf.store.batch_read import load_batch

    columns = {
        name: [None if isinstance(x, float) and not math.isfinite(x) else x for x in col.tolist()]
        for name, col in load_batch(out).summary().items()
    }
    return {
        "out": str(out),
        "total": outcome.total,
        "skipped": outcome.skipped,
        "planned": outcome.planned,
        "wall_s": outcome.wall_s,
        "summary": columns,
    }


def add_export_options(p) -> None:
    """``--trajectories`` (a flag here) and the export settings it takes."""
    p.add_argument(
        "--trajectories",
        action="store_true",
        help="also export and verify each field's hardware trajectories in the worker: "
        "executed motion time, lower bound, ratio, export wall time and points per joint "
        "in the summary, a motion-time panel in the report",
    )
    from astrobot_mnf.cli.trajectory_options import add_export_settings

    add_export_settings(p, only_with="--trajectories")


def _export(args) -> dict:
    """``BatchSpec.export`` of the options: empty without ``--trajectories``."""
    from astrobot_mnf.batch.trajectory_job import export_settings

    given = [
        f"--{n}" for n in ("tolerance", "shorten", "accel") if getattr(args, n, None) is not None
    ]
    if not getattr(args, "trajectories", False):
        if given:
            raise InputError(f"{given[0]}: only with --trajectories")
        return {}
    if getattr(args, "transitions", False):
        raise InputError("--trajectories: not with --transitions")
    shorten = True if args.shorten is None else args.shorten
    return export_settings(args.tolerance, shorten, args.accel)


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
    if getattr(args, "transitions", False) and targets:
        raise InputError("--transitions: draws its own field pairs; drop --targets-dir")
    export = _export(args)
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
        **({"kind": "transition"} if getattr(args, "transitions", False) else {}),
        **({"kind": "trajectory", "export": export} if export else {}),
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

    check_size(spec)
    workers = cap_workers(args.workers, args.scheduler)
    # a non-batch file is refused by the writer, with or without --force
    check_output(args.out, "--out", HDF5_SUFFIXES, inputs)
    try:
        outcome = run_batch(
            spec,
            args.out,
            workers=workers,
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
    if getattr(args, "json", False):
        print_json(batch_json(args.out, outcome))
    elif not args.quiet:
        unit = "catalogs" if getattr(args, "command", None) == "assign-batch" else "fields"
        print(
            f"{args.out}: {outcome.skipped + outcome.planned}/{outcome.total} {unit} "
            f"({outcome.skipped} already done, {outcome.planned} planned in "
            f"{outcome.wall_s:.1f} s, {outcome.fields_per_minute:.1f} {unit}/min)"
        )
    return 0


def check_size(spec: BatchSpec) -> None:
    """Refuse a batch of more than :data:`MAX_JOBS` jobs before any is listed.

    Raises
    ------
    InputError
        Naming ``--fields`` (and the sweep's combinations when there is one).
    """
    combos = math.prod(len(values) for _, values in spec.sweep)
    jobs = spec.fields * combos
    if jobs <= MAX_JOBS:
        return
    if combos == 1:
        raise InputError(f"--fields: at most {MAX_JOBS} fields in one batch file, got {jobs}")
    raise InputError(
        f"--fields: {spec.fields} fields x {combos} --sweep combinations = {jobs} jobs; "
        f"at most {MAX_JOBS} in one batch file"
    )


def cpu_count() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def cap_workers(workers: int | None, scheduler: str | None) -> int | None:
    """``--workers`` checked, and capped at :func:`cpu_count` for local processes.

    A larger value runs ``cpu_count()`` workers and says so in one line on stderr.
    With a Dask scheduler address the workers are the cluster's, and the value is
    left alone.

    Raises
    ------
    InputError
        ``workers < 1``.
    """
    if workers is None:
        return None
    if workers < 1:
        raise InputError(f"--workers: must be >= 1, got {workers}")
    cpus = cpu_count()
    if workers > cpus and scheduler in (None, "local"):
        sys.stderr.write(
            f"astrobot-mnf: warning: --workers {workers} is more than the {cpus} CPUs "
            f"available; using {cpus}\n"
        )
        return cpus
    return workers
