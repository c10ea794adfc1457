"""``astrobot-mnf run`` (also ``astrobot-mnf LAYOUT.json``): the main job."""

from __future__ import annotations

import argparse

from astrobot_mnf.cli.common import print_json, read_layout
from astrobot_mnf.cli.layout_cmd import layout_summary


def register(sub) -> None:
    """Add the ``run`` command."""
    p = sub.add_parser("run", help="run the main job on a layout (default: bundled sdss-v-like)",
                       description="Validate a layout and summarise it.")
    p.add_argument("layout", nargs="?", default=None,
                   help="layout JSON file or bundled layout name (default: sdss-v-like)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    layout = read_layout(args.layout)
    summary = layout_summary(layout)
    if args.json:
        print_json(summary)
    else:
        print(f"layout {layout.name}: {summary['robots']} robots, {summary['fiducials']} "
              f"fiducials, coverage >=1/2/3: " + ", ".join(
                  f"{v:.1%}" for v in summary["coverage"].values()))
    return 0
