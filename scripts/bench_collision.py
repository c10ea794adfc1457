"""Benchmark the collision kernels, numba compile time and trajectory verification.

Usage::

    python scripts/bench_collision.py [--layouts sdss-v-like desi-5000] [--repeat N]
        [--fcl] [--cold] [--verify LAYOUT] [--seed S] [--json OUT]

Sections:

- kernel: one all-pairs clearance evaluation, with and without gradients, numpy
  reference (``numpy_pair_clearances``) vs compiled (``compiled_pair_clearances``),
  optionally FCL (``--fcl``). Median and best of ``--repeat`` runs.
- cold (``--cold``): numba compile time; clears the on-disk cache of
  ``astrobot_mnf/collision/compiled.py`` and times, in fresh processes, the import
  and the first call cold (cache cleared) and warm (cache filled).
- verify (``--verify LAYOUT``): plans one random field (seed ``--seed``) on the
  layout (a preset name or a layout JSON file), then, in a fresh process per
  kernel, times ``verify`` on its path and reports the peak RSS before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve()
CACHE_GLOB = "compiled.*.nb[ic]"


def _load_layout(spec: str):
    from astrobot_mnf.layout import load_layout, preset_layout

    return load_layout(spec) if spec.endswith(".json") else preset_layout(spec)


def _times(fn, repeat: int) -> tuple[float, float]:
    fn()  # warm-up (FCL objects are built lazily, numba loads its cache)
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), float(np.min(ts))


def bench_kernels(layouts, repeat: int, fcl: bool) -> list[dict]:
    """Per-evaluation time (ms) of all pairs, numpy vs compiled (vs FCL)."""
    from astrobot_mnf.collision import CollisionModel
    from astrobot_mnf.collision.compiled import compiled_pair_clearances
    from astrobot_mnf.collision.fcl_backend import fcl_clearances
    from astrobot_mnf.collision.pairs import numpy_pair_clearances
    from astrobot_mnf.kinematics import random_angles

    rows = []
    for spec in layouts:
        m = CollisionModel(_load_layout(spec))
        ang = m.prepare(random_angles(m.arrays, np.random.default_rng(0)))
        idx = (np.arange(len(m.rr_pairs)), np.arange(len(m.rf_pairs)), np.arange(m.n_robots))
        row = dict(
            layout=spec, robots=m.n_robots, rr_pairs=len(m.rr_pairs), rf_pairs=len(m.rf_pairs)
        )
        kernels = (("numpy", numpy_pair_clearances), ("compiled", compiled_pair_clearances))
        for grad in (True, False):
            for name, fn in kernels:

                def call(fn=fn, g=grad, m=m, ang=ang, idx=idx):
                    return fn(m, ang, *idx, gradients=g)

                med, best = _times(call, repeat)
                key = f"{name}_{'grad' if grad else 'nograd'}"
                row[key + "_ms"], row[key + "_best_ms"] = 1e3 * med, 1e3 * best
        # the guard's typical call: a few rows, no gradients
        sub = (np.arange(min(20, len(m.rr_pairs))), np.arange(0), np.arange(min(5, m.n_robots)))
        for name, fn in kernels:

            def call_sub(fn=fn, m=m, ang=ang, sub=sub):
                return fn(m, ang, *sub, gradients=False)

            med, best = _times(call_sub, 10 * repeat)
            row[f"{name}_subset_us"], row[f"{name}_subset_best_us"] = 1e6 * med, 1e6 * best
        if fcl:
            row["fcl_ms"] = 1e3 * _times(lambda m=m, ang=ang: fcl_clearances(m, ang), 3)[0]
        rows.append(row)
    return rows


_CHILD_FIRST_CALL = """
import time, json
from pathlib import Path
def hwm():
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")
t0 = time.perf_counter()
import numpy as np
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.layout import preset_layout
m = CollisionModel(preset_layout("demo-19"))
rss0 = hwm()
t1 = time.perf_counter()
import numba
t2 = time.perf_counter()
from astrobot_mnf.collision.compiled import compiled_pair_clearances
ang = m.prepare(m.arrays.fold)
idx = (np.arange(len(m.rr_pairs)), np.arange(len(m.rf_pairs)), np.arange(m.n_robots))
t3 = time.perf_counter()
compiled_pair_clearances(m, ang, *idx, gradients=True)
t4 = time.perf_counter()
print(json.dumps(dict(numba_import_s=t2 - t1, module_import_s=t3 - t2, first_call_s=t4 - t3,
                      rss_before_numba_mb=rss0, rss_after_first_call_mb=hwm())))
"""


def bench_cold() -> dict:
    """Compile time: first call with the numba cache cleared, then with it filled."""
    import astrobot_mnf.collision as coll

    cache_dir = Path(coll.__file__).parent / "__pycache__"
    removed = 0
    for f in cache_dir.glob(CACHE_GLOB):
        f.unlink()
        removed += 1
    out = {"cache_files_removed": removed}
    for label in ("cold", "warm", "warm2"):
        res = subprocess.run(
            [sys.executable, "-c", _CHILD_FIRST_CALL], capture_output=True, text=True, check=True
        )
        out[label] = json.loads(res.stdout.strip().splitlines()[-1])
    return out


def _plan_path(spec: str, seed: int, dest: Path) -> dict:
    if dest.is_file():  # a path kept from an earlier run (--path-cache)
        return json.loads(dest.with_suffix(".json").read_text())
    from astrobot_mnf.collision import CollisionModel
    from astrobot_mnf.coordination.config import RunConfig
    from astrobot_mnf.coordination.field import run_random_field

    m = CollisionModel(_load_layout(spec))
    t0 = time.perf_counter()
    res = run_random_field(m, seed, RunConfig())
    wall = time.perf_counter() - t0
    path = np.ascontiguousarray(res.paths, dtype=float)
    np.save(dest, path)
    info = dict(plan_wall_s=wall, steps=int(len(path) - 1), reached=int(np.sum(res.reached)))
    dest.with_suffix(".json").write_text(json.dumps(info))
    return info


def _peak_rss_mb() -> float:
    """Peak RSS (MB) of this process image: VmHWM (ru_maxrss also counts the parent
    at fork time on Linux, which would hide the child's own peak)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _verify_child(spec: str, path_file: str, module_file: str = "") -> dict:
    """Run in a fresh process: time verify on the saved path, peak RSS before/after.

    ``module_file``: a verify module to use instead of the installed one (the
    reference run of ``--reference COMMIT``).
    """
    from astrobot_mnf.collision import CollisionModel, verify

    if module_file:
        import importlib.util

        spec_ = importlib.util.spec_from_file_location("verify_reference", module_file)
        mod = sys.modules["verify_reference"] = importlib.util.module_from_spec(spec_)
        spec_.loader.exec_module(mod)
        verify = mod.verify

    m = CollisionModel(_load_layout(spec))
    path = np.load(path_file)
    rss0 = _peak_rss_mb()
    t0 = time.perf_counter()
    rep = verify(m, path)
    first = time.perf_counter() - t0  # includes loading compiled code in a fresh process
    rss1 = _peak_rss_mb()
    t0 = time.perf_counter()
    verify(m, path)
    wall = time.perf_counter() - t0
    return dict(
        verify_first_s=first,
        verify_s=wall,
        peak_rss_before_mb=rss0,
        peak_rss_after_mb=rss1,
        verify_peak_extra_mb=rss1 - rss0,
        path_mb=path.nbytes / 2**20,
        ok=rep.ok,
        n_collisions=rep.n_collisions,
        min_clearance=rep.min_clearance,
        n_checks=rep.n_checks,
    )


def bench_verify(spec: str, seed: int, kernels, cache=None, reference=None) -> dict:
    """Plan one field, then verify its path in fresh processes (one per kernel).

    With ``reference`` (a git commit), also run that commit's ``collision/verify.py``.
    """
    with tempfile.TemporaryDirectory() as tmp:
        dest = Path(cache) if cache else Path(tmp) / "path.npy"
        out = _plan_path(spec, seed, dest)
        out.update(layout=spec, seed=seed)
        runs = [(k, k, "") for k in kernels]
        if reference:
            ref = Path(tmp) / "verify_reference.py"
            src = subprocess.run(
                ["git", "show", f"{reference}:astrobot_mnf/collision/verify.py"],
                capture_output=True, text=True, check=True, cwd=HERE.parent.parent,
            ).stdout  # fmt: skip
            ref.write_text(src)
            runs.append((f"reference {reference}", "numpy", str(ref)))
        for label, kernel, module in runs:
            env = dict(os.environ, ASTROBOT_MNF_KERNEL=kernel)
            res = subprocess.run(
                [sys.executable, str(HERE), "--_verify-child", spec, str(dest), module],
                capture_output=True,
                text=True,
                check=True,
                env=env,
            )
            out[label] = json.loads(res.stdout.strip().splitlines()[-1])
    return out


def _print_kernels(rows) -> None:
    print(f"{'layout':<14}{'robots':>7}{'pairs':>8}  per evaluation, ms (median / best)")
    for r in rows:
        pairs = r["rr_pairs"] + r["rf_pairs"]
        for g in ("grad", "nograd"):
            n, c = r[f"numpy_{g}_ms"], r[f"compiled_{g}_ms"]
            print(
                f"{r['layout']:<14}{r['robots']:>7}{pairs:>8}  {g:<7} numpy {n:8.3f} / "
                f"{r[f'numpy_{g}_best_ms']:.3f}   compiled {c:7.3f} / "
                f"{r[f'compiled_{g}_best_ms']:.3f}   x{n / c:.1f}"
            )
        n, c = r["numpy_subset_us"], r["compiled_subset_us"]
        print(
            f"{r['layout']:<14}{'':>15}  20 rr + 5 bd rows, us: numpy {n:.1f} / "
            f"{r['numpy_subset_best_us']:.1f}   compiled {c:.1f} / "
            f"{r['compiled_subset_best_us']:.1f}"
        )
        if "fcl_ms" in r:
            print(f"{'':<29}FCL {r['fcl_ms']:.1f}")


def main(argv=None) -> int:
    """Run the benchmark, print a table and optionally write JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--layouts", nargs="*", default=["sdss-v-like", "desi-5000"])
    ap.add_argument("--repeat", type=int, default=30, help="timed repeats per kernel")
    ap.add_argument("--fcl", action="store_true", help="also time FCL (slow)")
    ap.add_argument("--cold", action="store_true", help="measure numba compile time")
    ap.add_argument("--verify", metavar="LAYOUT", help="plan a field and time verify on it")
    ap.add_argument("--seed", type=int, default=0, help="field seed for --verify")
    ap.add_argument("--kernels", nargs="+", default=["numpy", "compiled"])
    ap.add_argument("--path-cache", metavar="NPY", help="keep/reuse the planned path here")
    ap.add_argument("--json", metavar="OUT", help="write the results to this JSON file")
    ap.add_argument("--reference", metavar="COMMIT", help="also verify with COMMIT's verify.py")
    ap.add_argument("--_verify-child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._verify_child:
        print(json.dumps(_verify_child(*args._verify_child)))
        return 0
    result = {"machine": platform.platform(), "python": platform.python_version()}
    if args.cold:
        result["cold"] = cold = bench_cold()
        for k in ("cold", "warm", "warm2"):
            v = cold[k]
            print(
                f"numba {k:<5}: import numba {v['numba_import_s']:.2f} s, compiled module "
                f"{v['module_import_s']:.2f} s, first call {v['first_call_s']:.2f} s, "
                f"peak RSS {v['rss_before_numba_mb']:.0f} -> {v['rss_after_first_call_mb']:.0f} MB"
            )
    if args.layouts:
        result["kernels"] = rows = bench_kernels(args.layouts, args.repeat, args.fcl)
        _print_kernels(rows)
    if args.verify:
        result["verify"] = v = bench_verify(
            args.verify, args.seed, args.kernels, args.path_cache, args.reference
        )
        print(
            f"verify {v['layout']} seed {v['seed']}: {v['steps']} steps, "
            f"plan {v['plan_wall_s']:.1f} s"
        )
        for k in [k for k in v if isinstance(v[k], dict)]:
            r = v[k]
            print(
                f"  {k:<18} verify {r['verify_first_s']:.2f} s first, {r['verify_s']:.2f} s again;"
                f" RSS {r['peak_rss_before_mb']:.0f} -> "
                f"{r['peak_rss_after_mb']:.0f} MB (+{r['verify_peak_extra_mb']:.0f})  ok={r['ok']} "
                f"min={r['min_clearance']:.6f} checks={r['n_checks']}"
            )
    if args.json:
        out = Path(args.json)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
