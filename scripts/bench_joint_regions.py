"""Benchmark planning around forbidden joint regions placed across the plain plan's way.

For each field seed: plan the random field on the layout (as ``astrobot-mnf run LAYOUT
--seed S``); then give every robot that moved a square forbidden region (``--size`` deg
a side) centred on the configuration its plain path passes half way through its motion,
kept only when it holds neither the robot's fold nor its target; plan the same targets
again and report completeness, the verification (collisions and region entries), the
regions the plan still enters (must be 0), the steps against the plain plan, the
verification of the exported trajectories and the wall time (rough: the machine is
shared).

    .venv/bin/python scripts/bench_joint_regions.py --layout demo-19 --seeds 0-9 \
        --json bench-results/joint-regions.json

``--watch`` instead plans the SDSS-V wok imported with and without kaiju's fiducial
watch (interleaved, the same seeds) and compares completeness, steps and plan time.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import time

import numpy as np
from bench_trajectories import seed_list  # scripts/ is on the path when run

import astrobot_mnf as am
from astrobot_mnf.collision import verify
from astrobot_mnf.layout.model import JointRegion
from astrobot_mnf.trajectories import build_trajectories


def squares_across(layout, plain, size_deg: float):
    """The layout with a square region on every robot's plain way (and how many)."""
    h = math.radians(size_deg) / 2
    robots, n = list(layout.robots), 0
    paths = plain.paths
    for i in np.flatnonzero(plain.has_target).tolist():
        moved = np.flatnonzero(np.any(paths[:, i] != paths[0, i], axis=1))
        if not moved.size:
            continue
        a, b = paths[(moved[0] + moved[-1]) // 2, i]
        square = ((a - h, b - h), (a + h, b - h), (a + h, b + h), (a - h, b + h))
        region = JointRegion(polygon=square)
        ends = (paths[0, i], paths[-1, i], layout.arrays.fold[i])
        if any(region.contains(*q) for q in ends):
            continue
        robots[i] = dataclasses.replace(robots[i], forbidden=(region,))
        n += 1
    return dataclasses.replace(layout, robots=tuple(robots)), n


def bench_field(layout, seed: int, size_deg: float) -> dict:
    """Plan one field plain and with the squares; one row of the table."""
    targets = am.random_targets(layout, seed=seed)
    plain = am.plan(layout, targets)
    boxed, n_regions = squares_across(layout, plain, size_deg)
    model = am.collision_model(boxed, plain.config.buffer_mm)
    crossed = sum(c.kind == "joint-region" for c in verify(model, plain.paths).collisions)
    t0 = time.perf_counter()
    res = am.plan(boxed, targets, plain.config)
    t1 = time.perf_counter()
    table = boxed.joint_regions
    entered = int(np.isfinite(table.entry(res.paths[:-1], res.paths[1:])).any(axis=0).sum())
    tr = build_trajectories(res, model)
    v = res.verification
    return {
        "seed": seed,
        "robots": int(plain.has_target.sum()),
        "regions": n_regions,
        "plain_crossed": int(crossed),
        "plain_completeness": plain.completeness,
        "completeness": res.completeness,
        "collisions": int(v["n_collisions"]),
        "entered": entered,
        "plain_steps": len(plain.paths) - 1,
        "steps": len(res.paths) - 1,
        "export_verified": tr.report["verified"],
        "plan_wall_s": t1 - t0,
    }


def compare_watch(seeds: list[int]) -> dict:
    """Plan the wok with and without the fiducial watch; print and return the timings."""
    from pathlib import Path

    from astrobot_mnf.layout.importers import import_sdss_v

    tables = Path(__file__).resolve().parent.parent / "tests/data/sdss-kaiju-1.4.1"
    files = [tables / f for f in ("positionerTable.csv", "wokCoords.csv", "fiducialCoords.csv")]
    layouts = {w: import_sdss_v(*files, fiducial_watch=w) for w in (False, True)}
    am.plan(layouts[True], am.random_targets(layouts[True], seed=seeds[0]))  # warm-up: kernels
    print("| seed | watch | done % | steps | verified | plan s |")
    print("|---|---|---|---|---|---|")
    rows = []
    for seed in seeds:
        for watch, lay in layouts.items():
            t0 = time.perf_counter()
            res = am.plan(lay, am.random_targets(lay, seed=seed))
            wall = time.perf_counter() - t0
            ok = res.verification["ok"]
            rows.append({"seed": seed, "watch": watch, "steps": len(res.paths) - 1, "wall_s": wall})
            print(f"| {seed} | {watch} | {100 * res.completeness:.1f} | {len(res.paths) - 1} "
                  f"| {ok} | {wall:.2f} |")  # fmt: skip
    med = {w: statistics.median(r["wall_s"] for r in rows if r["watch"] == w) for w in (0, 1)}
    pairs = list(zip(rows[::2], rows[1::2], strict=True))  # (without, with) per seed
    ratio = [b["wall_s"] / a["wall_s"] for a, b in pairs]
    agg = {
        "median_wall_s_without": med[0],
        "median_wall_s_with": med[1],
        "median_ratio": statistics.median(ratio),
        "same_steps": all(a["steps"] == b["steps"] for a, b in pairs),
    }
    print(json.dumps(agg))
    return {"rows": rows, "aggregate": agg}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layout", default="demo-19")
    ap.add_argument("--seeds", default="0-9", help="e.g. 0-9 or 0,3,5-7")
    ap.add_argument("--size", type=float, default=20.0, help="square side (deg)")
    ap.add_argument("--json", help="write rows and aggregates to this file")
    ap.add_argument("--watch", action="store_true", help="the wok with and without the watch")
    args = ap.parse_args(argv)
    if args.watch:
        _write(args.json, compare_watch(seed_list(args.seeds)))
        return 0
    layout = am.load_layout(args.layout)
    head = "| seed | robots | regions | plain crossed | plain done % | done % | collisions | "
    head += "entered | plain steps | steps | export verified | plan s |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    rows = []
    for seed in seed_list(args.seeds):
        r = bench_field(layout, seed, args.size)
        rows.append(r)
        print(
            f"| {seed} | {r['robots']} | {r['regions']} | {r['plain_crossed']} "
            f"| {100 * r['plain_completeness']:.1f} | {100 * r['completeness']:.1f} "
            f"| {r['collisions']} | {r['entered']} | {r['plain_steps']} | {r['steps']} "
            f"| {r['export_verified']} | {r['plan_wall_s']:.2f} |"
        )
    agg = {
        "fields": len(rows),
        "complete_fields": sum(r["completeness"] == 1.0 for r in rows),
        "collisions": sum(r["collisions"] for r in rows),
        "entered": sum(r["entered"] for r in rows),
        "median_steps_ratio": statistics.median(r["steps"] / r["plain_steps"] for r in rows),
    }
    print(json.dumps(agg))
    _write(args.json, {"rows": rows, "aggregate": agg})
    return 0


def _write(path: str | None, doc: dict) -> None:
    if path:
        from pathlib import Path

        from astrobot_mnf.atomic import write_text_atomic

        Path(path).parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(path, json.dumps(doc, indent=1))


if __name__ == "__main__":
    raise SystemExit(main())
