"""Soak test: many random fields on every preset geometry, kill -9 mid-batch, resume.

Runs ``astrobot-mnf batch`` (the real planner, FCL verification of every field) as
subprocesses, each in its own session. A batch is killed with SIGKILL at a random
time with probability ``--kill-prob`` (up to ``--max-kills`` times) and then rerun,
which resumes it. Counted and checked:

- fields planned, and the FCL-verified collisions of every field (must be 0);
- kills, resumes, and processes of a killed batch still alive 5 s after the kill
  (must be 0);
- lost fields: a field finished before a kill but missing or changed after the
  resume, or a field missing at the end (must be 0).

The bulk of the fields are small grids with the geometry of each preset (so that
thousands of fields fit in an hour on two cores); ``--full-fields`` adds fields
on the full bundled presets.

Example::

    python scripts/soak.py --fields 2000 --workdir /tmp/soak --json soak.json
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np

from astrobot_mnf.layout import GEOMETRIES, HexSpec, generate_hex, save_layout

#: Small grids with each preset's geometry (name -> spec).
SMALL = {
    "sdss-v-r2": HexSpec(GEOMETRIES["sdss-v"], 22.4, rings=2, outer_fiducials=3),
    "sdss-v-r3-fid": HexSpec(GEOMETRIES["sdss-v"], 22.4, rings=3, fiducial_every=3),
    "moons-r2": HexSpec(GEOMETRIES["moons"], 25.0, rings=2),
    "desi-r3": HexSpec(GEOMETRIES["desi"], 10.4, rings=3, outer_fiducials=4),
    "desi-petal-r4": HexSpec(GEOMETRIES["desi"], 10.4, rings=4, sector=(0.0, 120.0)),
}
FULL = ("demo-19", "sdss-v-like", "moons-like", "desi-petal-like", "sdss-v-wok")


def _finished(path) -> dict:
    """Job -> summary_json of the finished fields (the file must not be being written)."""
    out = {}
    try:
        with h5py.File(path, "r", locking=False) as f:
            for g in f["fields"].values():
                if g.attrs.get("finished", False):
                    out[int(g.attrs["job"])] = g.attrs["summary_json"]
    except (OSError, KeyError):
        pass
    return out


def _alive(pgid: int) -> list[int]:
    """Pids of process group ``pgid`` that still run (exited zombies not counted)."""
    r = subprocess.run(["ps", "-o", "pid=,stat=", "-g", str(pgid)], capture_output=True, text=True)
    rows = [ln.split() for ln in r.stdout.splitlines() if ln.strip()]
    return [int(p) for p, st in rows if not st.startswith("Z")]


def _survivors(pgid: int, wait_s: float = 5.0) -> list[int]:
    t0 = time.monotonic()
    while True:
        pids = _alive(pgid)
        if not pids or time.monotonic() - t0 > wait_s:
            return pids
        time.sleep(0.2)


def _group_rss_mb(pgid: int) -> float:
    """Resident memory of every process of group ``pgid`` together, MB."""
    r = subprocess.run(["ps", "-o", "rss=", "-g", str(pgid)], capture_output=True, text=True)
    return sum(int(x) for x in r.stdout.split() if x.isdigit()) / 1024


def _watch(proc, timeout: float, worker_at: float | None, rec: dict) -> None:
    """Wait for ``proc`` (raises ``TimeoutExpired`` after ``timeout`` s), sampling the
    group's memory; at ``worker_at`` s, SIGKILL one of its pool workers."""
    t0 = time.monotonic()
    while proc.poll() is None:
        now = time.monotonic() - t0
        if now > timeout:
            raise subprocess.TimeoutExpired(proc.args, timeout)
        rec["peak_rss_mb"] = max(rec["peak_rss_mb"], _group_rss_mb(proc.pid))
        if worker_at is not None and now > worker_at:
            kids = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True)
            pids = [int(x) for x in kids.stdout.split()]
            # the pool's workers are the children of the forkserver, itself a child
            grand = [
                int(x)
                for c in pids
                for x in subprocess.run(
                    ["pgrep", "-P", str(c)], capture_output=True, text=True
                ).stdout.split()
            ]
            if grand:  # none yet (the pool is starting): try again on the next poll
                with contextlib.suppress(ProcessLookupError):
                    os.kill(grand[-1], signal.SIGKILL)
                    rec["worker_kills"] += 1
                worker_at = None
        time.sleep(0.25)


def run_one(layout, fields, seed, out, args, rng, est_s) -> dict:
    """One batch to completion, killed and resumed at random; returns its record."""
    cmd = [sys.executable, "-m", "astrobot_mnf.cli.main", "batch", str(layout)]
    cmd += ["--fields", str(fields), "--seed", str(seed), "--out", str(out), "--quiet"]
    cmd += ["--workers", str(args.workers), "--set", f"max_steps={args.max_steps}"]
    rec = {"layout": str(layout), "fields": fields, "seed": seed, "kills": 0, "resumes": 0}
    rec.update(survivors=0, lost=0, errors=[], worker_kills=0, peak_rss_mb=0.0)
    before_kills: dict = {}
    t0 = time.monotonic()
    while True:
        if rec["kills"]:  # every run after a kill resumes the batch
            rec["resumes"] += 1
        proc = subprocess.Popen(
            cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        kill = rec["kills"] < args.max_kills and rng.random() < args.kill_prob
        worker_at = rng.uniform(0.3, est_s) if rng.random() < args.worker_kill_prob else None
        try:
            _watch(proc, rng.uniform(0.5, 1.2 * est_s) if kill else args.timeout, worker_at, rec)
        except subprocess.TimeoutExpired:
            if not kill:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                rec["errors"].append("timeout")
                break
            os.kill(proc.pid, signal.SIGKILL)  # the batch process only, like a crash
            proc.wait()
            rec["kills"] += 1
            left = _survivors(proc.pid)
            rec["survivors"] += len(left)
            if left:
                os.killpg(proc.pid, signal.SIGKILL)
            before_kills.update(_finished(out))
            continue
        err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
        if proc.returncode != 0:
            rec["errors"].append(f"rc {proc.returncode}: {err.strip()[-300:]}")
        break
    rec["wall_s"] = time.monotonic() - t0
    final = _finished(out)
    # a field finished before a kill must still be there, unchanged
    rec["lost"] = sum(1 for j, s in before_kills.items() if final.get(j) != s)
    rec["lost"] += len(set(range(fields)) - set(final))
    rows = [json.loads(s) for s in final.values()]
    rec["planned"] = len(rows)
    rec["collisions"] = int(sum(r.get("collisions", 0) or 0 for r in rows))
    comp = [r["completeness"] for r in rows if r.get("completeness") is not None]
    rec["completeness_mean"] = float(np.mean(comp)) if comp else None
    mins = [r["min_clearance"] for r in rows if r.get("min_clearance") is not None]
    rec["min_clearance"] = float(min(mins)) if mins else None
    return rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fields", type=int, default=2000, help="fields on the small grids")
    ap.add_argument("--batch-size", type=int, default=50, help="fields per batch")
    ap.add_argument("--full-fields", type=int, default=2, help="fields per full preset")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--max-steps", type=int, default=1500)
    ap.add_argument("--kill-prob", type=float, default=0.6, help="chance of a kill per run")
    ap.add_argument(
        "--worker-kill-prob", type=float, default=0.0, help="chance per run of killing one worker"
    )
    ap.add_argument("--max-kills", type=int, default=3, help="kills per batch at most")
    ap.add_argument("--timeout", type=float, default=3600.0, help="per uninterrupted run (s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workdir", default="soak-work")
    ap.add_argument("--json", help="write the records and totals to this file")
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    work = Path(args.workdir)
    work.mkdir(parents=True, exist_ok=True)
    plan = []
    for name, spec in SMALL.items():
        path = work / f"{name}.json"
        save_layout(generate_hex(spec, name=name), path)
    names = list(SMALL)
    k = 0
    while sum(f for _, f in plan) < args.fields:
        n = min(args.batch_size, args.fields - sum(f for _, f in plan))
        plan.append((work / f"{names[k % len(names)]}.json", n))
        k += 1
    plan += [(name, args.full_fields) for name in FULL if args.full_fields > 0]
    records, est = [], {}
    t0 = time.monotonic()
    for b, (layout, n) in enumerate(plan):
        out = work / f"batch{b:04d}.h5"
        for stale in (out, Path(str(out) + ".lock")):
            stale.unlink(missing_ok=True)
        rec = run_one(layout, n, args.seed * 100_000 + b, out, args, rng, est.get(layout, 20.0))
        if not rec["kills"]:
            est[layout] = rec["wall_s"]
        records.append(rec)
        print(
            f"[{b + 1}/{len(plan)}] {Path(str(layout)).stem:14s} "
            f"fields {rec['planned']:4d}/{n:<4d} "
            f"collisions {rec['collisions']} kills {rec['kills']}+{rec['worker_kills']}w "
            f"resumes {rec['resumes']} rss {rec['peak_rss_mb']:.0f} MB "
            f"survivors {rec['survivors']} lost {rec['lost']} "
            f"errors {len(rec['errors'])} ({rec['wall_s']:.0f} s)",
            flush=True,
        )
    keys = ("planned", "collisions", "kills", "worker_kills", "resumes", "survivors", "lost")
    totals = {k: sum(r[k] for r in records) for k in keys}
    # memory flat: the peak of the group in the last quarter of the batches vs the first
    rss = [r["peak_rss_mb"] for r in records if r["peak_rss_mb"]]
    q = max(1, len(rss) // 4)
    totals["rss_first_quarter_mb"] = max(rss[:q]) if rss else 0.0
    totals["rss_last_quarter_mb"] = max(rss[-q:]) if rss else 0.0
    totals["errors"] = sum(len(r["errors"]) for r in records)
    totals["batches"] = len(records)
    totals["wall_s"] = time.monotonic() - t0
    print("totals: " + ", ".join(f"{k} {v:.0f}" for k, v in totals.items()))
    if args.json:
        Path(args.json).write_text(json.dumps({"totals": totals, "records": records}, indent=1))
    bad = totals["collisions"] or totals["lost"] or totals["survivors"] or totals["errors"]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
