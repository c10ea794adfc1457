#!/usr/bin/env python
"""Completeness of one layout's random fields under RunConfig variants (ablations).

Each variant is a JSON object of RunConfig overrides; every variant plans the same
seeds. Prints a table; ``--json OUT`` writes per-field numbers.

Example (the ablation table in docs/method-astrobots.md)::

    python scripts/ablate_coordination.py sdss-v-like --seeds 20 \\
        '{}' '{"max_escapes": 0}' '{"association": "none"}' '{"escape_single_joint": false}'
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

import numpy as np

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.coordination import RunConfig, run_random_field
from astrobot_mnf.layout import preset_layout


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("layout", help="preset name (demo-19, sdss-v-like, moons-like, ...)")
    p.add_argument("variants", nargs="+", help="JSON objects of RunConfig overrides")
    p.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 (default 20)")
    p.add_argument("--json", help="write per-field numbers here")
    args = p.parse_args(argv)
    model = CollisionModel(preset_layout(args.layout))
    out = []
    print(f"{'variant':40s} {'mean':>8s} {'min':>8s} {'complete':>9s} {'coll':>4s} {'wall s':>7s}")
    for text in args.variants:
        config = dataclasses.replace(RunConfig(), **json.loads(text))
        rows = []
        for seed in range(args.seeds):
            r = run_random_field(model, seed, config)
            rows.append(
                {
                    "seed": seed,
                    "completeness": r.completeness,
                    "collisions": r.collisions,
                    "wall_s": r.wall_s,
                }
            )
        comp = np.array([r["completeness"] for r in rows])
        print(
            f"{text:40s} {comp.mean():8.2%} {comp.min():8.2%} "
            f"{int((comp == 1).sum()):>4d}/{len(comp):<4d} "
            f"{sum(r['collisions'] for r in rows):4d} "
            f"{np.mean([r['wall_s'] for r in rows]):7.2f}",
            flush=True,
        )
        out.append({"variant": json.loads(text), "fields": rows})
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"layout": args.layout, "results": out}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
