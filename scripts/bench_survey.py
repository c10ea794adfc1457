"""Benchmark survey assignment: a mock SDSS-V field, calibration minimums, exposures.

Usage::

    python scripts/bench_survey.py --targets 3000 --exposures 3 --min-sky 20 \\
        --min-standards 10 --json survey.json
    python scripts/bench_survey.py --sectors 6 --min-sky-per-region 3 \\
        --min-standards-per-region 2 --json sectors.json

The catalog is :func:`astrobot_mnf.assignment.mock.survey_catalog` on sdss-v-wok:
70 % BOSS science, 20 % APOGEE science, 5 % sky, 5 % standards (on BOSS fibers),
3 priority classes and 1-3 visits on the science targets. ``--sectors S`` gives the
robots S angular regions (the wok tables have none), to exercise per-region
minimums. Every exposure is planned. Prints a table; writes JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import sys
import time

import numpy as np

from astrobot_mnf.assignment import AssignConfig
from astrobot_mnf.assignment.mock import survey_catalog
from astrobot_mnf.assignment.survey_model import Requirements
from astrobot_mnf.assignment.survey_run import assign_survey
from astrobot_mnf.cli.common import read_layout
from astrobot_mnf.collision import CollisionModel


def with_sectors(layout, sectors: int):
    """``layout`` with ``sectors`` equal angular regions ``s1`` .. (by base angle)."""
    robots = []
    for r in layout.robots:
        angle = math.atan2(r.y, r.x) % (2 * math.pi)
        k = min(sectors - 1, int(angle / (2 * math.pi / sectors)))
        robots.append(dataclasses.replace(r, region=f"s{k + 1}"))
    return dataclasses.replace(layout, robots=tuple(robots))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--layout", default="sdss-v-wok")
    ap.add_argument("--targets", type=int, default=3000)
    ap.add_argument("--exposures", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--min-sky", type=int, default=20)
    ap.add_argument("--min-standards", type=int, default=10)
    ap.add_argument("--min-sky-per-region", type=int, default=0)
    ap.add_argument("--min-standards-per-region", type=int, default=0)
    ap.add_argument("--sectors", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    layout = read_layout(args.layout)
    if args.sectors:
        layout = with_sectors(layout, args.sectors)
    model = CollisionModel(layout)
    cat = survey_catalog(layout, args.targets, args.seed)
    req = Requirements(
        exposures=args.exposures,
        min_sky=args.min_sky,
        min_standards=args.min_standards,
        min_sky_per_region=args.min_sky_per_region,
        min_standards_per_region=args.min_standards_per_region,
    )
    t0 = time.perf_counter()
    res = assign_survey(model, cat, req, AssignConfig(time_limit_s=args.time_limit))
    wall = time.perf_counter() - t0
    s = res.summary()
    c = res.problem.cands
    metro = [
        r for e in s["exposures"] for r in e["assignments"] if r["fiber"] not in ("boss", "apogee")
    ]
    print(f"{layout.name}: {len(cat)} targets, {args.exposures} exposures, wall {wall:.1f} s")
    print(f"candidates {len(c)}, usable {s['usable_candidates']}, conflicts {s['conflicts']}")
    print("| class | completed weight | bound | gap | status |")
    for k in s["classes"]:
        print(f"| {k['priority']} | {k['weight']:g} | {k['upper_bound']:.6g} | {k['gap']:.2%} | "
              f"{k['status']} |")  # fmt: skip
    print("| exposure | assigned | sky | standard | planned | collisions | rounds |")
    for e in s["exposures"]:
        print(f"| {e['exposure']} | {e['assigned']} | {e['sky']} | {e['standard']} | "
              f"{e['planned_completeness']:.2%} | {e['collisions']} | {e['rounds']} |")  # fmt: skip
    need = len(s["calibration"])
    print(f"minimums met: {need - len(s['unmet'])} of {need}; completed {s['completed']} "
          f"({s['completed_science']} science); non-science fibers used: {len(metro)}")  # fmt: skip
    print(f"solver {s['solver_wall_s']:.1f} s, build {sum(s['timings'].values()):.1f} s")
    if args.json:
        out = {"args": vars(args), "wall_s": wall, "python": sys.version.split()[0],
               "machine": platform.machine(), "summary": s}  # fmt: skip
        with open(args.json, "w") as fh:
            json.dump(
                out, fh, indent=1, default=lambda v: v.item() if hasattr(v, "item") else str(v)
            )
    return 0 if not metro and not s["unmet"] and np.isfinite(wall) else 1


def _plain(value):
    return value.item() if hasattr(value, "item") else str(value)


if __name__ == "__main__":
    raise SystemExit(main())
