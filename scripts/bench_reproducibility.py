#!/usr/bin/env python
"""How far a last-bit difference in one elementary function moves a plan.

Another CPU's SIMD maths library (numpy's AVX-512 loops, for instance) returns, for a
share of arguments, a result one unit in the last place (ulp) away from this machine's.
This script emulates that: it wraps one function of :mod:`astrobot_mnf.numerics` so
that a seeded half of its results move by one ulp, plans the bench fields with and
without the perturbation, and reports steps, reached robots and the largest joint-path
difference (degrees). It measures the sensitivity that the reproducibility promise
guards against (docs/reproducibility.md); the planner itself is unchanged.

Example (the table in docs/reproducibility.md)::

    python scripts/bench_reproducibility.py --json bench-results/reproducibility.json
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from astrobot_mnf import numerics
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.coordination import RunConfig, run_random_field
from astrobot_mnf.layout import preset_layout

FIELDS = [("sdss-v-like", s) for s in range(5)] + [("desi-petal-like", 0), ("desi-petal-like", 1)]
FUNCTIONS = ("sincos", "arctan2")  # the numpy-side calls: targets, inverse kinematics


def _perturbed(fn, seed: int):
    rng = np.random.default_rng(seed)

    def nudge(v):
        v = np.asarray(v, dtype=float)
        flip = rng.random(v.shape) < 0.5
        return np.where(flip, np.nextafter(v, np.inf), v)

    def wrapped(*args, **kw):
        out = fn(*args, **kw)
        return tuple(nudge(o) for o in out) if isinstance(out, tuple) else nudge(out)

    return wrapped


def _plan(model, seed):
    r = run_random_field(model, seed, RunConfig())
    return r.steps, set(r.robot_ids[r.reached].tolist()), r.paths


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", help="write the rows here")
    args = ap.parse_args()
    rows = []
    print(f"{'field':20s} {'function':8s} {'steps':>11s} {'reached':>11s} {'max dq deg':>11s}")
    for layout, seed in FIELDS:
        model = CollisionModel(preset_layout(layout))
        steps0, reached0, paths0 = _plan(model, seed)
        for name in FUNCTIONS:
            original = getattr(numerics, name)
            setattr(numerics, name, _perturbed(original, seed))
            try:
                steps, reached, paths = _plan(model, seed)
            finally:
                setattr(numerics, name, original)
            t = min(len(paths), len(paths0))
            dq = float(np.max(np.abs(paths[:t] - paths0[:t]))) if t else math.nan
            row = {
                "field": f"{layout}-{seed}",
                "function": name,
                "steps": [steps0, steps],
                "reached": [len(reached0), len(reached)],
                "reached_differ": len(reached0 ^ reached),
                "max_dq_deg": math.degrees(dq),
                "bitwise_equal": bool(np.array_equal(paths, paths0)),
            }
            rows.append(row)
            print(
                f"{row['field']:20s} {name:8s} {steps0:5d}->{steps:<5d} "
                f"{len(reached0):5d}->{len(reached):<5d} {row['max_dq_deg']:11.3g}"
            )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
