"""Planning time of this tree against another checkout, interleaved round by round.

Each round starts one fresh process per tree (this one first, then the baseline, or
the other way round on odd rounds); each process plans a warm-up field (numba's cache
load) and then the measured fields, and reports planning + verification wall time
(``wall_s``), steps and reached counts. On a shared machine only the ratio of the two
columns in one run means anything.

Example (the baseline is a ``git worktree`` of an older commit)::

    git worktree add /tmp/base 02d7e0a
    python scripts/bench_compare.py --baseline /tmp/base --layout desi-5000 --seeds 0 1
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent

CHILD = r"""
import json, sys
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.coordination import RunConfig, run_random_field
from astrobot_mnf.layout import PRESETS, bundled_layout_path, load_layout, preset_layout

def layout(name):
    return preset_layout(name) if name in PRESETS else load_layout(bundled_layout_path(name))

run_random_field(CollisionModel(layout("demo-19")), 0, RunConfig())  # warm-up
name, seeds = sys.argv[1], [int(s) for s in sys.argv[2:]]
model = CollisionModel(layout(name))
out = []
for s in seeds:
    r = run_random_field(model, s, RunConfig())
    out.append({"seed": s, "wall_s": r.wall_s, "steps": r.steps,
                "reached": int(r.reached.sum()), "collisions": int(r.collisions)})
print(json.dumps(out))
"""


def _run(tree: Path, layout: str, seeds: list[int]) -> list[dict]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    proc = subprocess.run(
        [sys.executable, "-c", CHILD, layout, *map(str, seeds)],
        capture_output=True, text=True, env=env, cwd=tree, check=True, timeout=3600,
    )  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--baseline", required=True, type=Path, help="the other checkout")
    ap.add_argument("--layout", default="desi-5000")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", type=Path, help="write every row here")
    args = ap.parse_args(argv)
    if not (args.baseline / "astrobot_mnf").is_dir():
        print(f"--baseline: {args.baseline} holds no astrobot_mnf package", file=sys.stderr)
        return 2
    trees = {"this": HERE, "baseline": args.baseline.resolve()}
    rows = []
    for k in range(args.rounds):
        order = list(trees) if k % 2 == 0 else list(trees)[::-1]
        for name in order:
            for rec in _run(trees[name], args.layout, args.seeds):
                rows.append({"round": k, "tree": name, **rec})
    print(f"{args.layout}, {args.rounds} rounds, planning + verification wall_s (median)")
    print(f"{'seed':>6} {'this':>9} {'baseline':>9} {'ratio':>7}  steps (this/base)  reached")
    for s in args.seeds:
        med = {}
        for name in trees:
            sel = [r for r in rows if r["tree"] == name and r["seed"] == s]
            med[name] = statistics.median(r["wall_s"] for r in sel)
            last = sel[-1]
            med[name + "_steps"], med[name + "_reached"] = last["steps"], last["reached"]
        print(
            f"{s:>6} {med['this']:>9.3f} {med['baseline']:>9.3f} "
            f"{med['this'] / med['baseline']:>7.3f}  {med['this_steps']}/{med['baseline_steps']}"
            f"  {med['this_reached']}/{med['baseline_reached']}"
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
