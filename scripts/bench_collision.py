"""Benchmark clearance+gradient evaluations of all neighbour pairs, numpy vs FCL.

Usage: ``python scripts/bench_collision.py [--repeat N] [--json OUT]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.kinematics import random_angles
from astrobot_mnf.layout import preset_layout


def _time(fn, repeat: int) -> float:
    fn()  # warm-up (FCL objects are built lazily)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    """Run the benchmark, print a table and optionally write JSON."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--layouts", nargs="+", default=["sdss-v-like", "desi-5000"])
    ap.add_argument("--repeat", type=int, default=20, help="timed repeats (best is kept)")
    ap.add_argument("--fcl-repeat", type=int, default=3, help="timed repeats for FCL")
    ap.add_argument("--json", metavar="OUT", help="write the results to this JSON file")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    rows = []
    for name in args.layouts:
        layout = preset_layout(name)
        m = CollisionModel(layout)
        ang = random_angles(m.arrays, rng)
        t_np = _time(lambda m=m, ang=ang: m.clearances(ang), args.repeat)
        t_fcl = _time(lambda m=m, ang=ang: m.fcl_clearances(ang), args.fcl_repeat)
        rows.append(
            dict(
                layout=name,
                robots=m.n_robots,
                rr_pairs=len(m.rr_pairs),
                rf_pairs=len(m.rf_pairs),
                numpy_ms=1e3 * t_np,
                fcl_ms=1e3 * t_fcl,
                numpy_evals_per_s=1 / t_np,
                fcl_evals_per_s=1 / t_fcl,
            )
        )
    hdr = (
        f"{'layout':<14}{'robots':>7}{'pairs':>8}{'numpy ms':>10}{'FCL ms':>10}"
        f"{'numpy ev/s':>12}{'FCL ev/s':>10}"
    )
    print(hdr)
    for r in rows:
        print(
            f"{r['layout']:<14}{r['robots']:>7}{r['rr_pairs'] + r['rf_pairs']:>8}"
            f"{r['numpy_ms']:>10.3f}{r['fcl_ms']:>10.1f}{r['numpy_evals_per_s']:>12.0f}"
            f"{r['fcl_evals_per_s']:>10.1f}"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(
                {
                    "machine": platform.platform(),
                    "python": platform.python_version(),
                    "results": rows,
                },
                fh,
                indent=2,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
