"""Benchmark the residual-cluster stage: every robot home, or proven unreachable.

Usage::

    python scripts/bench_local.py [--fields sdss-v-wok:0-49 sdss-v-like:0-99]
        [--set NAME=VALUE ...] [--json OUT]

Plans each random field (``run_random_field``, default settings: the stage is on) and
prints one row per field that needed the stage (robots solved locally, proven
unreachable, still failing, the stage's wall time and samples, collisions verified),
then per layout the totals and the stage's wall time per field (median and worst over
the fields that needed it; the others run no local code at all).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def _fields(spec: str) -> tuple[str, list[int]]:
    name, _, seeds = spec.partition(":")
    lo, _, hi = seeds.partition("-")
    return name, list(range(int(lo), int(hi or lo) + 1))


def bench(specs: list[str], settings: dict | None = None) -> dict:
    """Plan every field of ``specs`` (``layout:first-last``) with ``RunConfig`` settings
    ``settings`` (flat names, as ``--set`` takes them); rows and totals."""
    from astrobot_mnf.collision import CollisionModel
    from astrobot_mnf.coordination import RunConfig, run_random_field
    from astrobot_mnf.layout import bundled_layout_path, load_layout

    rows, totals = [], []
    for spec in specs:
        name, seeds = _fields(spec)
        model = CollisionModel(load_layout(bundled_layout_path(name)))
        walls, unexplained, collisions, fields_local = [], 0, 0, 0
        solved = unreachable = failing = 0
        for s in seeds:
            t0 = time.perf_counter()
            res = run_random_field(model, s, RunConfig().with_values(settings or {}))
            wall = time.perf_counter() - t0
            sm = res.summary()
            collisions += sm["collisions"]
            local = res.strategy.get("local")
            if local is None:
                continue
            fields_local += 1
            walls.append(local["wall_s"])
            solved += len(local["solved"])
            unreachable += len(local["unreachable"])
            failing += sm["n_failed"] - len(local["unreachable"])
            left = [int(r) for r in sm["failed"] if r not in local["unreachable"]]
            unexplained += sm["n_failed"] != len(local["unreachable"])
            rows.append(
                {
                    "layout": name,
                    "seed": s,
                    "solved": local["solved"],
                    "unreachable": local["unreachable"],
                    "still_failing": left,
                    "local_wall_s": local["wall_s"],
                    "samples": local["samples"],
                    "local_steps": local["steps"],
                    "field_wall_s": wall,
                    "collisions": sm["collisions"],
                }
            )
        totals.append(
            {
                "layout": name,
                "fields": len(seeds),
                "fields_local": fields_local,
                "solved": solved,
                "unreachable": unreachable,
                "still_failing": failing,
                "unexplained_fields": unexplained,
                "collisions": collisions,
                "local_wall_median_s": float(np.median(walls)) if walls else 0.0,
                "local_wall_worst_s": float(np.max(walls)) if walls else 0.0,
            }
        )
    return {"fields": rows, "totals": totals}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fields", nargs="+", default=["sdss-v-wok:0-49", "sdss-v-like:0-99"])
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--json", metavar="OUT", help="write the results to this JSON file")
    args = ap.parse_args()
    from astrobot_mnf.coordination.settings import parse_assignment

    settings = dict((n, v[0]) for n, v in (parse_assignment(s, False) for s in args.set))
    out = bench(args.fields, settings)
    print("layout       seed  solved  unreachable  failing  local s  samples  collisions")
    for r in out["fields"]:
        print(
            f"{r['layout']:<12} {r['seed']:>4}  {len(r['solved']):>6}  {len(r['unreachable']):>11}"
            f"  {len(r['still_failing']):>7}  {r['local_wall_s']:>7.3f}  {r['samples']:>7}"
            f"  {r['collisions']:>10}"
        )
    print()
    for t in out["totals"]:
        print(
            f"{t['layout']}: {t['fields']} fields, {t['fields_local']} needed the stage; "
            f"solved {t['solved']}, unreachable {t['unreachable']}, still failing "
            f"{t['still_failing']} ({t['unexplained_fields']} fields unexplained); "
            f"collisions {t['collisions']}; local wall per field median "
            f"{t['local_wall_median_s']:.3f} s, worst {t['local_wall_worst_s']:.3f} s"
        )
    if args.json:
        from astrobot_mnf.atomic import write_text_atomic

        write_text_atomic(args.json, json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
