#!/usr/bin/env python
"""Benchmark astrobot coordination: completeness, steps, motion and wall time, memory.

For each layout and method, plans ``--fields`` random fields (seeds 0..F-1) in a
fresh worker process (so its peak RSS is the run's own) and prints a table; with
``--json OUT`` writes every field's numbers as well.

Example (the table in docs/performance.md)::

    python scripts/bench_coordination.py --json bench-results/coordination.json
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import resource
import sys
import time

import numpy as np

DEFAULT_SETS = [
    ("demo-19", 20),
    ("sdss-v-like", 20),
    ("moons-like", 20),
    ("desi-petal-like", 20),
    ("desi-5000", 3),
]


def _worker(layout_name: str, method: str, fields: int, overrides: dict, queue) -> None:
    from astrobot_mnf.collision import CollisionModel
    from astrobot_mnf.coordination import RunConfig, run_random_field
    from astrobot_mnf.layout import preset_layout

    t0 = time.perf_counter()
    model = CollisionModel(preset_layout(layout_name))
    setup = time.perf_counter() - t0
    config = RunConfig(method=method, **overrides)
    rows = []
    for seed in range(fields):
        res = run_random_field(model, seed, config)
        rows.append(
            {
                "seed": seed,
                "targets": int(res.has_target.sum()),
                "completeness": res.completeness,
                "failed": int((res.has_target & ~res.reached).sum()),
                "collisions": res.collisions,
                "steps": res.steps,
                "motion_time_s": res.motion_time_s,
                "wall_s": res.wall_s,
                "rounds": res.strategy.get("rounds"),
                "escapes": res.strategy.get("escapes"),
            }
        )
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    queue.put(
        {
            "layout": layout_name,
            "method": method,
            "robots": model.n_robots,
            "setup_s": setup,
            "peak_rss_mb": peak_mb,
            "fields": rows,
        }
    )


def run_set(layout_name: str, method: str, fields: int, overrides: dict) -> dict:
    """Run one (layout, method) set in a fresh process and return its numbers."""
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_worker, args=(layout_name, method, fields, overrides, queue))
    proc.start()
    out = queue.get()
    proc.join()
    rows = out["fields"]
    comp = np.array([r["completeness"] for r in rows])
    out["summary"] = {
        "completeness_mean": float(comp.mean()),
        "completeness_min": float(comp.min()),
        "fields_complete": int(np.sum(comp == 1.0)),
        "fields": len(rows),
        "collisions_total": int(sum(r["collisions"] for r in rows)),
        "steps_mean": float(np.mean([r["steps"] for r in rows])),
        "motion_time_s_mean": float(np.mean([r["motion_time_s"] for r in rows])),
        "wall_s_mean": float(np.mean([r["wall_s"] for r in rows])),
        "wall_s_max": float(np.max([r["wall_s"] for r in rows])),
        "wall_ms_per_robot_step": float(
            np.mean([r["wall_s"] / r["steps"] for r in rows]) / out["robots"] * 1e3
        ),
    }
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--layouts", nargs="*", help="layout:fields pairs, e.g. sdss-v-like:20")
    p.add_argument("--methods", nargs="*", default=["mnf", "dnf"])
    p.add_argument("--max-steps", type=int, default=None, help="override RunConfig.max_steps")
    p.add_argument("--json", help="write all numbers to this JSON file")
    args = p.parse_args(argv)
    sets = DEFAULT_SETS
    if args.layouts:
        sets = [(s.split(":")[0], int(s.split(":")[1]) if ":" in s else 20) for s in args.layouts]
    overrides = {"max_steps": args.max_steps} if args.max_steps else {}
    results = []
    head = (
        f"{'layout':16s} {'method':6s} {'robots':>6s} {'fields':>6s} {'compl mean':>10s} "
        f"{'compl min':>9s} {'complete':>8s} {'coll':>4s} {'steps':>6s} {'motion s':>8s} "
        f"{'wall s':>7s} {'wall max':>8s} {'peak MB':>7s}"
    )
    print(head)
    print("-" * len(head))
    for name, fields in sets:
        for method in args.methods:
            r = run_set(name, method, fields, overrides)
            s = r["summary"]
            print(
                f"{name:16s} {method:6s} {r['robots']:6d} {s['fields']:6d} "
                f"{s['completeness_mean']:10.2%} {s['completeness_min']:9.2%} "
                f"{s['fields_complete']:>4d}/{s['fields']:<3d} {s['collisions_total']:4d} "
                f"{s['steps_mean']:6.0f} {s['motion_time_s_mean']:8.1f} "
                f"{s['wall_s_mean']:7.2f} {s['wall_s_max']:8.2f} {r['peak_rss_mb']:7.0f}",
                flush=True,
            )
            results.append(r)
    if args.json:
        from pathlib import Path

        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"argv": sys.argv, "results": results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
