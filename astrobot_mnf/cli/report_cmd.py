"""``astrobot-mnf report``: figures and summaries of a batch file."""

from __future__ import annotations

import argparse
from pathlib import Path

from astrobot_mnf.cli.outputs import check_output_dir
from astrobot_mnf.errors import InputError


def register(sub) -> None:
    """Add the ``report`` command."""
    p = sub.add_parser(
        "report",
        help="figures and summary of a batch file",
        description="The incomplete fields (seed or targets file, failed robots with "
        "reasons and blocking neighbours, the command that plans each alone), "
        "completeness per field and versus each swept setting, per-robot start and "
        "moving times, completeness versus time and failure reasons: PNG figures plus "
        "report.md, a self-contained report.html and report.json. For a file of "
        "'astrobot-mnf assign-batch': assigned fraction, weight, gap, planned "
        "completeness and wall time versus catalog density, ILP against greedy.",
    )
    p.add_argument("batch", help="batch HDF5 file of 'astrobot-mnf batch' or 'assign-batch'")
    p.add_argument(
        "-o",
        "--outdir",
        default=None,
        help="output directory (default: BATCH_report next to the file)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object on stdout (the report's summary, as in report.json) "
        "instead of the headline",
    )
    p.set_defaults(func=_report)


def _report(args: argparse.Namespace) -> int:
    from astrobot_mnf.viz.report import report_and_headline  # matplotlib only when needed

    path = Path(args.batch)
    if not path.is_file():
        raise InputError(f"{args.batch}: batch file not found")
    outdir = Path(args.outdir) if args.outdir else path.with_name(path.stem + "_report")
    check_output_dir(outdir, "-o", inputs=[path])
    try:
        report, line = report_and_headline(path, outdir)
    except OSError as exc:  # the directory was checked; this is a full disk or a race
        raise InputError(f"cannot write: {exc.strerror or exc}", str(outdir)) from None
    if args.json:
        from astrobot_mnf.cli.common import print_json

        print_json(report)
    else:
        print(line)
    return 0
