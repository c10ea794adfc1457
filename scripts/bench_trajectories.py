"""Benchmark trajectory export: shortening, points per joint, verification of the export.

For each field seed: plan the random field (as ``astrobot-mnf run LAYOUT --seed S``),
build the exported trajectories (``build_trajectories``), and report motion time over
the lower bound (raw plan and exported), points per joint, the verification of the
exported knots and the wall time (rough: the machine is shared).

    .venv/bin/python scripts/bench_trajectories.py --layout sdss-v-like --seeds 0-19 \
        --json bench-results/trajectories.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import astrobot_mnf as am
from astrobot_mnf.trajectories import TOLERANCE_DEG, build_trajectories


def seed_list(spec: str) -> list[int]:
    """``"0-19"`` or ``"0-4,7"`` -> the seeds (the benchmarks' ``--seeds`` option)."""
    out = []
    for part in spec.split(","):
        a, _, b = part.partition("-")
        out.extend(range(int(a), int(b or a) + 1))
    return out


def bench_field(layout, seed: int, tolerance: float, shorten: bool) -> dict:
    """Plan one field and export it; one row of the table."""
    t0 = time.perf_counter()
    res = am.plan(layout, am.random_targets(layout, seed=seed))
    t1 = time.perf_counter()
    tr = build_trajectories(res, tolerance_deg=tolerance, shorten_motion=shorten)
    t2 = time.perf_counter()
    r = tr.report
    return {
        "seed": seed,
        "robots": r["robots"],
        "completeness": res.completeness,
        "raw_ratio": r["raw_ratio"],
        "ratio": r["ratio"],
        "motion_time_s": r["motion_time_s"],
        "lower_bound_s": r["lower_bound_s"],
        "pts_joint_median": r["points_per_joint"]["median"],
        "pts_joint_max": r["points_per_joint"]["max"],
        "verified": r["verified"],
        "collisions": r["collisions"],
        "min_clearance_mm": r["min_clearance_mm"],
        "tightened_robots": r["tightened_robots"],
        "shortened": r["shortened"],
        "late_robots": r["shorten"].get("late_robots"),
        "plan_wall_s": t1 - t0,
        "export_wall_s": t2 - t1,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layout", default="sdss-v-like")
    ap.add_argument("--seeds", default="0-19", help="e.g. 0-19 or 0,3,5-7")
    ap.add_argument("--tolerance", type=float, default=TOLERANCE_DEG, help="deg")
    ap.add_argument("--no-shorten", action="store_true")
    ap.add_argument("--json", help="write rows and aggregates to this file")
    args = ap.parse_args(argv)
    layout = am.load_layout(args.layout)
    rows = []
    head = "| seed | robots | done % | raw/LB | export/LB | pts/joint med | max | verified | "
    head += "min clear mm | tightened | late | plan s | export s |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for seed in seed_list(args.seeds):
        r = bench_field(layout, seed, args.tolerance, not args.no_shorten)
        rows.append(r)
        print(
            f"| {seed} | {r['robots']} | {100 * r['completeness']:.1f} | {r['raw_ratio']:.3f} "
            f"| {r['ratio']:.3f} | {r['pts_joint_median']:.0f} | {r['pts_joint_max']} "
            f"| {r['verified']} | {r['min_clearance_mm']:.4f} | {r['tightened_robots']} "
            f"| {r['late_robots']} | {r['plan_wall_s']:.1f} | {r['export_wall_s']:.1f} |",
            flush=True,
        )
    agg = {
        "fields": len(rows),
        "all_verified": all(r["verified"] for r in rows),
        "collisions": sum(r["collisions"] for r in rows),
        "median_raw_ratio": statistics.median(r["raw_ratio"] for r in rows),
        "median_ratio": statistics.median(r["ratio"] for r in rows),
        "max_ratio": max(r["ratio"] for r in rows),
        "never_worse": all(r["ratio"] <= r["raw_ratio"] + 1e-12 for r in rows),
        "median_pts_joint": statistics.median(r["pts_joint_median"] for r in rows),
        "max_pts_joint": max(r["pts_joint_max"] for r in rows),
        "min_clearance_mm": min(r["min_clearance_mm"] for r in rows),
    }
    print(json.dumps(agg, indent=1))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"args": vars(args), "rows": rows, "aggregate": agg}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
