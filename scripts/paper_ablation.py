"""Which of the two changes makes the paper's MNF complete and contact-free?

The tables solve alpha-dagger with S_i = 0 searched up to 1024 and limit every step
to a fraction of the agent's nearest clearance. This runs the densest Table 1 column
(100 agents, 50 obstacles) and Table 2's K = 5 column (the largest S_i(0)) with each
change on and off, normalized convention, MNF only:

- ``cap``: the earlier contact cap on alpha (stopping clearance 0.1 under the start
  attraction l1 + l3 S_i(0)), else no cap below 1024;
- ``frac``: steps limited to 0.4 of the nearest clearance, else plain clipped steps.

Usage::

    python scripts/paper_ablation.py --seeds 3 --json ablation.json

Prints one row per scenario and mode (completeness, contact-steps, steps, median
alpha, verified fraction) and a summary per mode; see docs/paper-reproduction.md.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np

from astrobot_mnf.coordination.gradient import coordinate
from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.paper.confined_mnf import ConfinedMNF

#: mode -> (contact-cap clearance or None, clearance fraction or None)
MODES = {
    "cap, plain steps (earlier tables)": (0.1, None),
    "cap, limited steps": (0.1, sc.CLEARANCE_FRACTION),
    "no cap, plain steps": (None, None),
    "no cap, limited steps (tables now)": (None, sc.CLEARANCE_FRACTION),
}


def scenario(table: int, seed: int):
    """(setup, scene, q0) of Table 1's densest column or Table 2's K = 5 swarm."""
    if table == 1:
        setup = sc.TABLE1[3]
        scene, q0 = sc.make_scenario(setup, 1000 * 4 + seed)
    else:
        setup = sc.TABLE2[0]
        scene, q0 = sc.make_scenario(setup, ex.TABLE2_SWARM_SEED + seed)
    ex.memoize_distances(scene)
    return setup, scene, q0


def run(table: int, seed: int, clearance, fraction) -> dict:
    """One MNF run of one scenario under one mode."""
    setup, scene, q0 = scenario(table, seed)
    mnf = ConfinedMNF(
        sc.mnf_params(setup),
        ex.association(setup),
        peer_mode="zero",
        spacing=sc.CP_SPACING,
        clearance=clearance,
    )
    mnf.prepare(scene, q0)
    cfg = replace(sc.coordinator_config("MNF"), clearance_fraction=fraction)
    res = coordinate(scene, ex.GradientOnly(mnf), cfg, q0)
    return {
        "table": table,
        "seed": seed,
        "completeness": float(res.reached.mean()),
        "contact_steps": int(res.collisions),
        "steps": int(res.steps),
        "alpha_median": float(np.median(mnf.alpha)),
        "verified": mnf.report()["verified"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds per scenario (default 3)")
    ap.add_argument("--json", help="write the rows here")
    args = ap.parse_args(argv)
    rows = []
    print(f"{'mode':36s} {'scenario':14s} compl  contacts steps  alpha  verified")
    for mode, (clearance, fraction) in MODES.items():
        for table in (1, 2):
            for seed in range(args.seeds):
                r = dict(run(table, seed, clearance, fraction), mode=mode)
                rows.append(r)
                label = f"T{table} seed {seed}"
                print(
                    f"{mode:36s} {label:14s} {r['completeness']:.3f} {r['contact_steps']:8d} "
                    f"{r['steps']:5d} {r['alpha_median']:6.1f} {r['verified']:.2f}",
                    flush=True,
                )
    print("\nper mode: mean completeness, min completeness, total contact-steps")
    for mode in MODES:
        sel = [r for r in rows if r["mode"] == mode]
        c = [r["completeness"] for r in sel]
        k = sum(r["contact_steps"] for r in sel)
        print(f"{mode:36s} {np.mean(c):.3f} {min(c):.3f} {k:5d}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
