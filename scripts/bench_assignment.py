"""Benchmark target assignment: acceptance catalogs, a density sweep, a 100k catalog.

Usage::

    python scripts/bench_assignment.py acceptance --json acc.json
    python scripts/bench_assignment.py density --seeds 3 --h5 dens.h5 --json dens.json \\
        --report dens_report
    python scripts/bench_assignment.py large --layout /tmp/desi-5000.json --targets 100000
    python scripts/bench_assignment.py loop --json loop.json

``acceptance``: sdss-v-like, uniform catalogs of 500 / 1,500 / 5,000 targets with
weights 1-3, 5 seeds each, ILP and greedy on the same build (one problem, both
methods), both planned. ``density``: catalog sizes from 0.25x to 10x the robot
count, ILP and greedy, not planned unless ``--plan``: an assignment batch
(``astrobot-mnf assign-batch``, the batch engine and file; resumable), with its
report page under ``--report``. ``large``: candidate search (and optionally the
whole assignment) of one big catalog. ``loop``: the plannability loop with a
deliberately weakened planner (no retries, no escapes) on moons-like and
sdss-v-like catalogs of 4x the robots, so that the first plan fails somewhere.
Prints a table; writes JSON.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time

import numpy as np

from astrobot_mnf.assignment import AssignConfig, assign_catalog, build_problem, random_catalog
from astrobot_mnf.assignment.batch_job import summary_row
from astrobot_mnf.assignment.candidates import find_candidates
from astrobot_mnf.cli.common import read_layout
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.coordination import RunConfig

DENSITIES = (0.25, 0.5, 1, 2, 3, 5, 10)


def record(model, catalog, method, seed, plan, time_limit, problem, build_s) -> dict:
    """One assignment run as a flat record (the batch summary row plus its catalog)."""
    cfg = AssignConfig(method=method, time_limit_s=time_limit, plan=plan)
    res = assign_catalog(model, catalog, cfg, RunConfig(seed=seed), problem=problem)
    row = summary_row(res, build_s)
    return {
        "targets": row["catalog"],
        "density": row["catalog"] / model.n_robots,
        "seed": seed,
        "method": method,
        **row,
        "assign_s": build_s + row["solve_s"],
    }


def run_catalogs(model, sizes, seeds, plan, time_limit) -> list[dict]:
    rows = []
    for n in sizes:
        for seed in seeds:
            cat = random_catalog(model.layout, int(n), seed)
            t0 = time.perf_counter()
            problem = build_problem(model, cat)
            build_s = time.perf_counter() - t0
            for method in ("ilp", "greedy"):
                r = record(model, cat, method, seed, plan, time_limit, problem, build_s)
                rows.append(r)
                print(_line(r), flush=True)
    return rows


def _line(r) -> str:
    comp = r["planned_completeness"]
    comp = "-" if comp is None else f"{comp:.3f}"
    return (
        f"{r['targets']:>6} {r['seed']:>3} {r['method']:<6} {r['status']:<19} "
        f"{r['assigned']:>5} {r['weight']:>7.0f} {r['weight_upper_bound']:>8.1f} {r['gap']:>7.2%} "
        f"{comp:>6} {r['collisions'] if r['collisions'] >= 0 else '-':>3} "
        f"{r['rounds']:>2} {r['idle_unexplained']:>3} {r['assign_s']:>6.2f} {r['plan_s']:>6.2f}"
    )


HEADER = (
    f"{'targets':>6} {'seed':>3} {'method':<6} {'status':<19} {'asgn':>5} {'weight':>7} "
    f"{'bound':>8} {'gap':>7} {'plan':>6} {'col':>3} {'rd':>2} {'unx':>3} "
    f"{'asg_s':>6} {'plan_s':>6}"
)


def summarise(rows) -> dict:
    """Per size and method: medians and the acceptance checks."""
    out = {}
    for n in sorted({r["targets"] for r in rows}):
        for m in ("ilp", "greedy"):
            sel = [r for r in rows if r["targets"] == n and r["method"] == m]
            out[f"{n}/{m}"] = {
                "catalogs": len(sel),
                "median_assign_s": float(np.median([r["assign_s"] for r in sel])),
                "median_wall_s": float(np.median([r["wall_s"] for r in sel])),
                "median_weight": float(np.median([r["weight"] for r in sel])),
                "max_gap": float(max(r["gap"] for r in sel)),
                "median_assigned": float(np.median([r["assigned"] for r in sel])),
                "all_planned_100": all(r["planned_completeness"] in (1.0, None) for r in sel),
                "collisions": int(sum(max(r["collisions"], 0) for r in sel)),
                "unexplained_idle": int(sum(r["idle_unexplained"] for r in sel)),
            }
    pairs = {}
    for r in rows:
        pairs.setdefault((r["targets"], r["seed"]), {})[r["method"]] = r["weight"]
    out["ilp_ge_greedy_everywhere"] = all(
        v["ilp"] >= v["greedy"] - 1e-9 for v in pairs.values() if len(v) == 2
    )
    return out


def large(args) -> dict:
    model = CollisionModel(read_layout(args.layout))
    cat = random_catalog(model.layout, args.targets, 0)
    t0 = time.perf_counter()
    cands = find_candidates(model, cat)
    t_c = time.perf_counter() - t0
    out = {
        "layout": model.layout.name,
        "robots": model.n_robots,
        "targets": args.targets,
        "candidates": len(cands),
        "candidates_s": t_c,
    }
    print(f"candidates: {len(cands)} for {args.targets} targets in {t_c:.2f} s")
    if args.full:
        t0 = time.perf_counter()
        p = build_problem(model, cat)
        out["build_s"] = time.perf_counter() - t0
        out["timings"] = p.timings
        out["conflicts"] = len(p.conflicts)
        for m in ("greedy", "ilp"):
            cfg = AssignConfig(method=m, time_limit_s=args.time_limit, plan=False)
            s = assign_catalog(model, cat, cfg, problem=p).summary()
            out[m] = {k: s[k] for k in ("assigned", "weight", "weight_upper_bound", "gap")}
            out[m].update(status=s["status"], solve_s=s["timings"]["solve_s"])
            print(m, out[m])
        print(f"build (candidates, blocks, conflicts): {out['build_s']:.2f} s {p.timings}")
    return out


def loop(args) -> list[dict]:
    out = []
    for name in ("moons-like", "sdss-v-like"):
        model = CollisionModel(read_layout(name))
        cat = random_catalog(model.layout, 4 * model.n_robots, 0)
        weak = RunConfig(seed=0, retries=0, max_escapes=0)
        cfg = AssignConfig(time_limit_s=args.time_limit)
        s = assign_catalog(model, cat, cfg, weak).summary()
        keys = ("status", "assigned", "solver_weight", "weight", "weight_upper_bound", "gap")
        keys += ("planned_completeness", "collisions")
        row = {"layout": name, "targets": len(cat), **{k: s[k] for k in keys}}
        row.update(rounds=s["rounds"], given_up=s["given_up"], idle=s["idle"], wall_s=s["wall_s"])
        row["per_round"] = [
            {"assigned": h["assigned"], "reached": h["reached"], "failed": h["failed"]}
            for h in s["rounds_detail"]
        ]
        print(json.dumps(row))
        out.append(row)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mode", choices=("acceptance", "density", "large", "loop"))
    ap.add_argument("--layout", default="sdss-v-like")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per size")
    ap.add_argument("--plan", action="store_true", help="density: plan every assignment")
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--targets", type=int, default=100_000, help="large: catalog size")
    ap.add_argument("--full", action="store_true", help="large: also conflicts and solvers")
    ap.add_argument("--json")
    ap.add_argument("--h5", help="density: the assignment batch file (resumed if it exists)")
    ap.add_argument("--report", metavar="DIR", help="density: write the batch report here")
    ap.add_argument("--workers", type=int, default=1, help="density: worker processes")
    args = ap.parse_args(argv)
    meta = {
        "command": " ".join(["python", *sys.argv]),
        "layout": args.layout,
        "machine": platform.platform(),
    }
    if args.mode in ("large", "loop"):
        out = {"large": large, "loop": loop}[args.mode](args)
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"meta": meta, args.mode: out}, f, indent=1)
        return 0
    if args.mode == "acceptance":
        model = CollisionModel(read_layout(args.layout))
        print(HEADER)
        rows = run_catalogs(
            model, (500, 1500, 5000), list(range(args.seeds or 5)), True, args.time_limit
        )
    else:
        rows = density(args)
    summary = summarise(rows)
    print(json.dumps(summary, indent=1))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"meta": meta, "summary": summary, "runs": rows}, f, indent=1)
    return 0


def density(args) -> list[dict]:
    """The density sweep as an assignment batch (resumable ``--h5``), its rows and report."""
    from astrobot_mnf.assignment.batch_job import make_spec
    from astrobot_mnf.batch import load_batch, run_batch

    if not args.h5:
        sys.exit("density: --h5 FILE (the batch file) is required")
    spec = make_spec(
        read_layout(args.layout),
        DENSITIES,
        ("ilp", "greedy"),
        args.seeds or 3,
        time_limit_s=args.time_limit,
        plan=args.plan,
    )
    run_batch(spec, args.h5, workers=args.workers, command_line=" ".join(["python", *sys.argv]))
    if args.report:
        from astrobot_mnf.viz.report import make_report

        make_report(args.h5, args.report)
    s = load_batch(args.h5).summary
    rows = []
    for i in range(len(s["job"])):
        r = {k: v[i].item() for k, v in s.items()}
        r.update(targets=r["catalog"], method=r["param_method"], density=r["param_density"])
        r["assign_s"] = r["build_s"] + r["solve_s"]
        if r["planned_completeness"] != r["planned_completeness"]:  # NaN: not planned
            r["planned_completeness"] = None
        rows.append(r)
    print(HEADER)
    for r in rows:
        print(_line(r))
    return rows


if __name__ == "__main__":
    sys.exit(main())
