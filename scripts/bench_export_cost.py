"""Benchmark the whole ``run`` command with and without ``--trajectories``, interleaved.

For each layout and field seed it runs, back to back, ``astrobot-mnf run LAYOUT --seed S
--json`` and the same with ``--trajectories`` (and, with ``--before DIR``, the same with
the package of another checkout, for a before/after comparison), and reports the wall
time of each command, the export's motion time over the lower bound, points per joint
and its verification. Wall times are rough on a shared machine; interleaving keeps the
load the same for the compared commands.

    .venv/bin/python scripts/bench_export_cost.py --layouts sdss-v-like,sdss-v-wok \\
        --seeds 0-19 --json bench-results/export_cost.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_trajectories import seed_list  # scripts/ is on the path when run

ROOT = Path(__file__).resolve().parents[1]


def _run(root: Path, layout: str, seed: int, traj: str | None) -> tuple[float, dict]:
    cmd = [sys.executable, "-m", "astrobot_mnf", "run", layout, "--seed", str(seed), "--json"]
    if traj:
        cmd += ["--trajectories", traj, "--force"]
    env = {**os.environ, "PYTHONPATH": str(root)}
    t0 = time.perf_counter()
    # run from the checkout's root: ``python -m`` puts the working directory first
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False, cwd=root)
    wall = time.perf_counter() - t0
    try:
        return wall, json.loads(p.stdout)
    except json.JSONDecodeError:
        return wall, {"error": p.stderr.strip().splitlines()[-1:]}


def bench(layout: str, seed: int, tmp: str, before: Path | None) -> dict:
    """Interleaved commands of one field; one row."""
    f = os.path.abspath(os.path.join(tmp, f"t-{layout}-{seed}.json"))
    w0, _ = _run(ROOT, layout, seed, None)
    w1, out = _run(ROOT, layout, seed, f)
    r = out.get("trajectories", {})
    row = {
        "layout": layout,
        "seed": seed,
        "wall_plain_s": w0,
        "wall_traj_s": w1,
        "cost": w1 / w0,
        "ratio": r.get("ratio"),
        "raw_ratio": r.get("raw_ratio"),
        "motion_time_s": r.get("motion_time_s"),
        "lower_bound_s": r.get("lower_bound_s"),
        "pts_joint_median": (r.get("points_per_joint") or {}).get("median"),
        "verified": r.get("verified"),
        "export_wall_s": r.get("export_wall_s"),
    }
    if before is not None:
        wb, ob = _run(before, layout, seed, f)
        rb = ob.get("trajectories", {})
        row.update(wall_before_s=wb, cost_before=wb / w0, ratio_before=rb.get("ratio"))
    return row


def _fmt(x, spec=".3f") -> str:
    return "n/a" if x is None else format(x, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layouts", default="sdss-v-like")
    ap.add_argument("--seeds", default="0-19")
    ap.add_argument("--before", type=Path, help="another checkout's root, run interleaved")
    ap.add_argument("--json", help="write rows and aggregates to this file")
    args = ap.parse_args(argv)
    rows = []
    print(
        "| layout | seed | plain s | traj s | cost | ratio | raw | pts/joint | verified |"
        + (" before s | before ratio |" if args.before else "")
    )
    with tempfile.TemporaryDirectory() as tmp:
        for layout in args.layouts.split(","):
            for seed in seed_list(args.seeds):
                r = bench(layout, seed, tmp, args.before)
                rows.append(r)
                line = (
                    f"| {layout} | {seed} | {r['wall_plain_s']:.1f} | {r['wall_traj_s']:.1f} "
                    f"| {r['cost']:.2f} | {_fmt(r['ratio'])} | {_fmt(r['raw_ratio'])} "
                    f"| {_fmt(r['pts_joint_median'], '.0f')} | {r['verified']} |"
                )
                if args.before:
                    line += f" {r['wall_before_s']:.1f} | {_fmt(r['ratio_before'])} |"
                print(line, flush=True)
    agg = {}
    for layout in args.layouts.split(","):
        rs = [r for r in rows if r["layout"] == layout]
        ratios = [r["ratio"] for r in rs if r["ratio"] is not None]
        agg[layout] = {
            "fields": len(rs),
            "all_verified": all(r["verified"] for r in rs),
            "median_ratio": statistics.median(ratios) if ratios else None,
            "max_ratio": max(ratios) if ratios else None,
            "median_pts_joint": statistics.median(r["pts_joint_median"] or 0 for r in rs),
            "median_cost": statistics.median(r["cost"] for r in rs),
        }
        if args.before:
            agg[layout]["median_cost_before"] = statistics.median(r["cost_before"] for r in rs)
            rb = [r["ratio_before"] for r in rs if r["ratio_before"] is not None]
            agg[layout]["median_ratio_before"] = statistics.median(rb) if rb else None
    print(json.dumps(agg, indent=1))
    if args.json:
        from astrobot_mnf.atomic import write_text_atomic

        write_text_atomic(args.json, json.dumps({"rows": rows, "aggregate": agg}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
