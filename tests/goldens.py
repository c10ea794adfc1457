"""The golden fields: whole planned fields whose results are held fixed, bit for bit.

``tests/data/goldens.json`` records, for every case, the steps, the reached and failed
robot ids, the collisions, the verified minimum clearance and a SHA-256 digest of the
joint paths. The reproducibility promise (docs/reproducibility.md) is that these are
the same bits on every x86-64 machine with the same package versions;
``tests/test_golden.py`` checks the recorded values and ``tests/test_reproducibility.py``
recomputes the fast cases under a reduced CPU feature set in a subprocess.

Run as a module from the repository root::

    python -m tests.goldens --write          # record every case (after a deliberate change)
    python -m tests.goldens --cases fast     # print the fast cases as JSON
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data" / "goldens.json"
BENCH = [("sdss-v-like", s) for s in range(5)] + [("moons-like", 0), ("moons-like", 1)]
BENCH += [("desi-petal-like", 0), ("desi-petal-like", 1), ("sdss-v-wok", 8), ("sdss-v-wok", 28)]
#: cases of the default suite (the rest run under ``-m slow``)
FAST = ("sdss-v-like-0", "desi-petal-like-1", "dnf-demo-19-3")


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()


def _field(layout: str, seed: int, **settings) -> dict:
    from astrobot_mnf.collision import CollisionModel
    from astrobot_mnf.coordination import RunConfig, run_random_field
    from astrobot_mnf.layout import PRESETS, bundled_layout_path, load_layout, preset_layout

    lay = preset_layout(layout) if layout in PRESETS else load_layout(bundled_layout_path(layout))
    res = run_random_field(CollisionModel(lay), seed, RunConfig(**settings))
    return {
        "steps": int(res.steps),
        "reached": [int(i) for i in res.robot_ids[res.reached]],
        "failed": [int(i) for i in res.robot_ids[res.failed]],
        "collisions": int(res.collisions),
        "min_clearance": float(res.verification["min_clearance"]),
        "path_sha": _digest(res.paths),
    }


def _paper() -> dict:
    """Table 1, column 0, seed 1000 with both potentials on the paper's point scene."""
    from astrobot_mnf.coordination import CoordinatorConfig, coordinate
    from astrobot_mnf.paper import scenarios as sc
    from astrobot_mnf.potentials import DNF, MNF, Association, DNFParams, MNFParams

    setup = sc.TABLE1[0]
    scene, q0 = sc.make_scenario(setup, 1000)
    cfg = dict(max_step=0.05, dt=1.0, max_steps=1500, tolerance=0.05, deadlock_window=300)
    params = MNFParams(lambda1=0.4, lambda2=setup.lambda2, lambda3=setup.lambda3, beta=10.0)
    mnf = MNF(params, Association.total(setup.agents))
    out = {}
    for key, pot, gamma in (
        ("mnf", mnf, 1.0),
        ("dnf", DNF(DNFParams(k=2.0, sensing_radius=1.5)), 200.0),
    ):
        res = coordinate(scene, pot, CoordinatorConfig(gamma=gamma, **cfg), q0)
        out[key] = {
            "steps": int(res.steps),
            "reached": int(res.reached.sum()),
            "collisions": int(res.collisions),
            "path_sha": _digest(res.paths),
        }
    return out


def cases() -> dict:
    """Every golden case by name: a function computing its record."""
    out = {f"{lay}-{seed}": (lambda lay=lay, seed=seed: _field(lay, seed)) for lay, seed in BENCH}
    out["forward-sdss-v-like-0"] = lambda: _field("sdss-v-like", 0, direction="forward")
    out["dnf-demo-19-3"] = lambda: _field("demo-19", 3, method="dnf")
    out["paper-t1c0-s1000"] = _paper
    return out


def recorded() -> dict:
    """The recorded goldens (``tests/data/goldens.json``)."""
    return json.loads(DATA.read_text())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.goldens", description=__doc__.split("\n")[0])
    ap.add_argument("--cases", default="all", help="'all', 'fast' or comma-separated names")
    ap.add_argument("--write", action="store_true", help=f"record into {DATA.name}")
    args = ap.parse_args(argv)
    table = cases()
    names = {"all": list(table), "fast": list(FAST)}.get(args.cases, args.cases.split(","))
    unknown = [n for n in names if n not in table]
    if unknown:
        print(f"--cases: unknown case(s) {', '.join(unknown)}", file=sys.stderr)
        return 2
    out = {n: table[n]() for n in names}
    if args.write:
        DATA.write_text(json.dumps(out, indent=1) + "\n")
    else:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
