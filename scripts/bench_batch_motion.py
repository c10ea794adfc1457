"""Benchmark ``batch --trajectories``: the whole batch command with and without the export,
interleaved, and the exported motion per field from the batch file's summary rows.

Runs ``astrobot-mnf batch LAYOUT --fields N --seed S --workers W --quiet`` without and
with ``--trajectories`` (``--repeats`` times each, alternating, each into a fresh file),
then prints the per-field table of the last ``--trajectories`` file (plan and export wall
time, exported motion, lower bound, ratio, raw ratio, points per joint, verified) and
the commands' wall times; writes everything as JSON.

    .venv/bin/python scripts/bench_batch_motion.py --layout sdss-v-like --fields 10 \
        --json bench-results/batch_motion.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import astrobot_mnf as am

COLUMNS = (
    "seed",
    "completeness",
    "wall_s",
    "export_wall_s",
    "executed_motion_s",
    "lower_bound_s",
    "executed_ratio",
    "raw_ratio",
    "points_per_joint",
    "points_per_joint_max",
    "export_verified",
)


def run_batch(args, out: Path, trajectories: bool) -> float:
    """Wall time (s) of one whole ``astrobot-mnf batch`` command into ``out``."""
    cmd = [sys.executable, "-m", "astrobot_mnf", "batch", args.layout, "--fields"]
    cmd += [str(args.fields), "--seed", str(args.seed), "--workers", str(args.workers)]
    cmd += ["--quiet", "--out", str(out), *(["--trajectories"] if trajectories else [])]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--layout", default="sdss-v-like")
    p.add_argument("--fields", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--repeats", type=int, default=1)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    walls: dict[str, list[float]] = {"without": [], "with": []}
    with tempfile.TemporaryDirectory() as tmp:
        last = None
        for r in range(args.repeats):
            for mode in ("without", "with"):
                out = Path(tmp) / f"{mode}{r}.h5"
                walls[mode].append(run_batch(args, out, mode == "with"))
                last = out if mode == "with" else last
        s = am.load_batch(last).summary()
    rows = [{c: s[c][k].item() for c in COLUMNS} for k in range(len(s["seed"]))]
    print("| " + " | ".join(COLUMNS) + " |")
    print("|" + "---|" * len(COLUMNS))
    for row in rows:
        cells = [f"{v:.3f}" if isinstance(v, float) else str(v) for v in row.values()]
        print("| " + " | ".join(cells) + " |")
    med = {m: statistics.median(w) for m, w in walls.items()}
    agg = {
        "fields": len(rows),
        "verified": sum(bool(r["export_verified"]) for r in rows),
        "ratio_median": statistics.median(r["executed_ratio"] for r in rows),
        "ratio_max": max(r["executed_ratio"] for r in rows),
        "raw_ratio_median": statistics.median(r["raw_ratio"] for r in rows),
        "points_per_joint_median": statistics.median(r["points_per_joint"] for r in rows),
        "plan_wall_s_sum": sum(r["wall_s"] for r in rows),
        "export_wall_s_sum": sum(r["export_wall_s"] for r in rows),
        "batch_wall_s_without": walls["without"],
        "batch_wall_s_with": walls["with"],
        "with_over_without": med["with"] / med["without"],
    }
    print(json.dumps(agg, indent=1))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"args": vars(args), "rows": rows, **agg}) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
