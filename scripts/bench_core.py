#!/usr/bin/env python
"""Benchmark the compiled per-step core: compiled vs numpy reference, process start, scale.

Every measurement runs in a fresh process (so peak RSS is that run's own):

1. ``reference``: the bench fields (sdss-v-like seeds 0-4, moons-like 0-1,
   desi-petal-like 0-1) planned with the compiled core and with the numpy reference
   (``ASTROBOT_MNF_KERNEL=numpy``), interleaved; steps, reached sets and min clearance
   must agree; CPU and wall per field of both.
2. ``start``: ``astrobot-mnf --help`` and ``astrobot-mnf sdss-v-like --seed 1 --json``
   as whole processes (warm caches), the latter with the compiled kernels (numba's
   cache, run ``astrobot-mnf build-kernels`` first) and with the numpy references
   (``ASTROBOT_MNF_KERNEL=numpy``), interleaved; median and best of ``--repeat``, CPU time too. With
   ``--baseline DIR`` (a checkout of another commit, e.g. ``git worktree add DIR REV``)
   the field also runs from that tree's sources in the same rounds, so the two
   commits are compared on the same machine state.
3. ``scale``: one field each of sdss-v-like, desi-5000 (and ``--big`` layouts):
   planning + verification wall (``wall_s``), CPU, microseconds per robot-step, peak RSS.

Example (the tables in docs/performance.md)::

    python scripts/bench_core.py --json bench-results/core.json
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

FIELD = r"""
import json, resource, sys, time
import astrobot_mnf as am
from astrobot_mnf.coordination import RunConfig, run_random_field
lay = am.load_layout(sys.argv[1]); m = am.collision_model(lay)
run_random_field(am.collision_model(am.load_layout("demo-19")), 0, RunConfig(max_steps=5))
out = []
for seed in map(int, sys.argv[2].split(",")):
    c0, w0 = time.process_time(), time.perf_counter()
    r = run_random_field(m, seed, RunConfig())
    out.append({"seed": seed, "steps": r.steps, "reached": [int(i) for i in r.robot_ids[r.reached]],
                "min_clearance": r.verification["min_clearance"], "collisions": r.collisions,
                "cpu_s": time.process_time() - c0, "wall_s": r.wall_s, "robots": m.n_robots})
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"fields": out, "peak_rss_mb": peak}))
"""
BENCH = [("sdss-v-like", "0,1,2,3,4"), ("moons-like", "0,1"), ("desi-petal-like", "0,1")]


def _field_run(layout: str, seeds: str, kernel: str) -> dict:
    env = dict(os.environ, ASTROBOT_MNF_KERNEL=kernel)
    proc = subprocess.run(
        [sys.executable, "-c", FIELD, layout, seeds], capture_output=True, text=True, env=env
    )
    if proc.returncode:
        raise SystemExit(proc.stderr)
    return json.loads(proc.stdout.splitlines()[-1])


def reference(rows: list) -> None:
    """Compiled vs numpy on the bench fields, alternating which runs first."""
    print(f"{'layout':16} {'seed':>4} {'steps':>6} {'same':>5} {'cpu cmp':>8} {'cpu np':>8}")
    for k, (layout, seeds) in enumerate(BENCH):
        order = ("compiled", "numpy") if k % 2 == 0 else ("numpy", "compiled")
        got = {kern: _field_run(layout, seeds, kern) for kern in order}
        for fc, fn in zip(got["compiled"]["fields"], got["numpy"]["fields"], strict=True):
            same = (
                fc["steps"] == fn["steps"]
                and fc["reached"] == fn["reached"]
                and abs(fc["min_clearance"] - fn["min_clearance"]) <= 1e-9
            )
            rows.append(
                {
                    "kind": "reference",
                    "layout": layout,
                    "seed": fc["seed"],
                    "steps": fc["steps"],
                    "identical": same,
                    "collisions": fc["collisions"] + fn["collisions"],
                    "cpu_compiled_s": fc["cpu_s"],
                    "cpu_numpy_s": fn["cpu_s"],
                    "wall_compiled_s": fc["wall_s"],
                    "wall_numpy_s": fn["wall_s"],
                }
            )
            r = rows[-1]
            print(
                f"{layout:16} {r['seed']:>4} {r['steps']:>6} {str(same):>5} "
                f"{r['cpu_compiled_s']:>8.3f} {r['cpu_numpy_s']:>8.3f}"
            )


def _process(args: list, kernel: str | None, tree: str | None = None):
    """Wall and CPU (user + system) seconds of one whole ``astrobot-mnf`` process
    (importing the package from ``tree`` when given), and its stdout."""
    env = dict(os.environ)
    if kernel is not None:
        env["ASTROBOT_MNF_KERNEL"] = kernel
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, (tree, env.get("PYTHONPATH"))))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "astrobot_mnf", *args],
        capture_output=True,
        text=True,
        env=env,
        # not the repository: "python -m" puts the working directory first on sys.path,
        # ahead of PYTHONPATH, so a baseline tree would import this checkout instead
        cwd=tempfile.gettempdir(),
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode:
        raise SystemExit(proc.stderr)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc.stdout


def start(rows: list, repeat: int, baseline: str | None = None) -> None:
    """Whole-process wall and CPU of --help and of one sdss-v-like field (warm caches):
    the compiled kernels against the numpy references, interleaved (``build-kernels``
    first), and the field from the ``baseline`` tree when given (its kernels auto-selected)."""
    field = ["sdss-v-like", "--seed", "1", "--json"]
    cases = [("--help", ["--help"], None, None)] + [
        (f"sdss-v-like field, {k}", field, k, None) for k in ("auto", "numpy")
    ]
    if baseline is not None:
        cases.append(("sdss-v-like field, baseline", field, None, baseline))
    got: dict = {case[0]: [] for case in cases}
    for _ in range(repeat):
        for label, args, kernel, tree in cases:
            got[label].append(_process(args, kernel, tree))
    for label, args, _, _ in cases:
        runs = got[label]
        walls, cpus = [r[0] for r in runs], [r[1] for r in runs]
        row = {
            "kind": "start",
            "what": label,
            "process_wall_s": statistics.median(walls),
            "process_wall_best_s": min(walls),
            "process_cpu_best_s": min(cpus),
        }
        if args[0] != "--help":
            row["planning_wall_s"] = statistics.median(json.loads(r[2])["wall_s"] for r in runs)
        rows.append(row)
        print(
            f"process {label:26} wall median {row['process_wall_s']:.3f} s, best "
            f"{row['process_wall_best_s']:.3f} s, CPU best {row['process_cpu_best_s']:.3f} s"
            + (f" (planning + verification {row['planning_wall_s']:.3f} s)" if len(row) > 5 else "")
        )


def scale(rows: list, layouts: list) -> None:
    """One field per layout: wall, CPU, cost per robot-step, peak RSS."""
    for layout in layouts:
        got = _field_run(layout, "0", "")
        f = got["fields"][0]
        us = 1e6 * f["cpu_s"] / (f["robots"] * f["steps"])
        rows.append(
            {
                "kind": "scale",
                "layout": layout,
                **{k: f[k] for k in ("robots", "steps", "cpu_s", "wall_s", "collisions")},
                "us_per_robot_step": us,
                "peak_rss_mb": got["peak_rss_mb"],
                "completeness": len(f["reached"]) / f["robots"],
            }
        )
        print(
            f"{Path(layout).stem:16} {f['robots']:>7} robots {f['steps']:>4} steps "
            f"wall {f['wall_s']:.2f} s cpu {f['cpu_s']:.2f} s {us:.2f} us/robot-step "
            f"peak {got['peak_rss_mb']:.0f} MB, {f['collisions']} collisions"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write every row here")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", choices=("reference", "start", "scale"))
    ap.add_argument("--big", nargs="*", default=[], help="more layout files for the scale table")
    ap.add_argument("--baseline", help="a checkout of another commit to time the start against")
    args = ap.parse_args()
    desi = Path("/tmp/astrobot-bench/desi-5000.json")
    if not desi.exists():
        desi.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(
            [
                sys.executable,
                "-m",
                "astrobot_mnf",
                "layout",
                "preset",
                "desi-5000",
                "-o",
                str(desi),
            ],
            check=True,
            capture_output=True,
        )
    rows: list = []
    if args.only in (None, "reference"):
        reference(rows)
    if args.only in (None, "start"):
        start(rows, args.repeat, args.baseline)
    if args.only in (None, "scale"):
        scale(rows, ["sdss-v-like", str(desi), *args.big])
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
