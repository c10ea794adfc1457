"""Tuning sweep of the DNF baseline's k and sensing radius (speed-normalized descent).

Run ``python -m astrobot_mnf.paper.tuning [--seeds N] [--json PATH]``. Scenario seeds
are ``900 + s`` per Table 1 column, disjoint from the table seeds (``1000 * (c + 1) + s``),
so the tables are not tuned on their own scenarios.
"""

from __future__ import annotations

import argparse
import itertools
import json

import numpy as np

from astrobot_mnf.coordination.gradient import coordinate
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.potentials.dnf import DecentralizedNF
from astrobot_mnf.potentials.params import DecentralizedNFParams

KS = (8.0, 16.0, 32.0)
RADII = (0.25, 0.5, 1.0)
TUNING_SEED = 900


def sweep(seeds: int = 2, columns=(0, 3), ks=KS, radii=RADII, first: int = 0) -> list[dict]:
    """Completeness and collisions of every (k, sensing radius) on the tuning scenarios."""
    rows = []
    for k, rs in itertools.product(ks, radii):
        compl, coll, tmax = [], 0, []
        for c in columns:
            for s in range(seeds):
                scene, q0 = sc.make_scenario(sc.TABLE1[c], TUNING_SEED + first + s)
                pot = DecentralizedNF(DecentralizedNFParams(k=k, sensing_radius=rs))
                r = coordinate(scene, pot, sc.coordinator_config("DNF"), q0)
                compl.append(float(np.mean(r.reached)))
                coll += int(r.collisions)
                tmax.append(int(np.max(r.convergence_step)))
        rows.append(
            {
                "k": k,
                "sensing_radius": rs,
                "completeness_mean": float(np.mean(compl)),
                "completeness_min": float(np.min(compl)),
                "collisions": coll,
                "max_step_reached": int(np.max(tmax)),
            }
        )
    return rows


def main(argv=None) -> int:
    """Print the sweep as a table (and write JSON with ``--json``)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--json")
    ap.add_argument("--k", type=float, nargs="*", default=list(KS))
    ap.add_argument("--radius", type=float, nargs="*", default=list(RADII))
    ap.add_argument("--columns", type=int, nargs="*", default=[0, 3])
    ap.add_argument("--first", type=int, default=0, help="first tuning seed offset")
    args = ap.parse_args(argv)
    rows = sweep(args.seeds, args.columns, args.k, args.radius, args.first)
    print(f"{'k':>5} {'R_s':>5} {'compl mean':>10} {'compl min':>9} {'coll':>5}")
    for r in rows:
        print(
            f"{r['k']:>5g} {r['sensing_radius']:>5g} {r['completeness_mean']:>10.3f} "
            f"{r['completeness_min']:>9.3f} {r['collisions']:>5}"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
