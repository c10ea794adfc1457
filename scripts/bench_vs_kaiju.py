#!/usr/bin/env python
"""Benchmark this toolkit's planner against the SDSS-V planner kaiju (greedy and MDP).

For each layout and field seed, kaiju's own generator draws the targets
(``setXYUniform`` + ``decollideGrid``, seeded); the same targets go, converted, to
kaiju greedy (``pathGenGreedy()``, kaiju's default: a deadlocked field runs to the step
limit), kaiju greedy stopping at a deadlock (``pathGenGreedy(stopIfDeadlock=True)``),
kaiju MDP (``pathGenMDP``) and ``plan_field``. The four runs of a field are
interleaved and their order is reversed from one field to the next.
kaiju plans its usual way, targets -> fold; ``plan_field`` plans its default way
(reverse: targets -> fold, re-planned without robots that cannot fold, played
backwards) and verifies the result; its ``wall_s`` includes the verification.

kaiju is not a dependency: build it outside the repository and pass ``--kaiju-path``
(default ``$KAIJU_PATH`` or ``.peers/kaiju``); without it the script says why and exits 0.

Example (the table in docs/performance.md)::

    bash ../shared/peers/build_kaiju.sh .venv/bin/python .peers/kaiju
    python scripts/bench_vs_kaiju.py --kaiju-path .peers/kaiju --fields 10 \\
        --verify-kaiju --json bench-results/vs-kaiju.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import kaiju_fields as kf  # noqa: E402

from astrobot_mnf.errors import InputError  # noqa: E402

PLANNERS = (*kf.MODES, "ours")
NOTE = (
    "wall and CPU times from a shared, loaded 2-core machine: only the ratios, measured "
    "interleaved, mean anything (CPU time, process_time of the planning call, is the less "
    "load-sensitive one)"
)


def hex500():
    """The ~500-robot hex: sdss-v geometry and pitch, no fiducials, sites within 260 mm.

    The same grid as ``astrobot-mnf layout hex --geometry sdss-v --diameter 520``.
    """
    from astrobot_mnf.layout import GEOMETRIES, PITCHES, HexSpec, generate_hex

    spec = HexSpec(GEOMETRIES["sdss-v"], PITCHES["sdss-v"], diameter=520.0)
    return generate_hex(spec, name="hex500", description="499-robot sdss-v hex, no fiducials")


def resolve_layout(name: str):
    """``hex500``, a bundled layout name, or a layout JSON path."""
    from astrobot_mnf.layout import bundled_layout_path, load_layout

    if name == "hex500":
        return hex500()
    path = Path(name)
    return load_layout(path if path.suffix == ".json" else bundled_layout_path(name))


def targets_from_kaiju(layout, kaiju_deg: np.ndarray, seed: int | None = None):
    """Our :class:`~astrobot_mnf.targets.Targets` (angles) from kaiju angles ``(N, 2)`` deg.

    Rows of ``kaiju_deg`` follow ``layout.robots``, robots built with
    :func:`kaiju_fields.kaiju_frame` of their orientation.
    """
    from astrobot_mnf.targets import Targets

    arr = layout.arrays
    ihat = np.array([kf.kaiju_frame(o)[0] for o in arr.orientation.tolist()])
    angles = kf.kaiju_to_ours(kaiju_deg[:, 0], kaiju_deg[:, 1], ihat, arr.orientation)
    return Targets(
        robot_ids=arr.ids.copy(),
        xy=np.full_like(angles, np.nan),
        angles=angles,
        layout_name=layout.name,
        seed=seed,
    )


def motion_stats(path: np.ndarray, dt: float, speed: float) -> dict:
    """Motion time and its lower bound for a path ``(T, N, 2)`` of joint angles.

    ``motion_s``: (last step at which any joint moves) x ``dt``. ``lower_bound_s``:
    the largest joint travel of any robot (start to end) / ``speed``, in the path's
    angle unit per second. ``ratio``: motion / lower bound (NaN if nothing moves).
    """
    path = np.asarray(path, float)
    moving = np.flatnonzero(np.any(path[1:] != path[:-1], axis=(1, 2)))
    motion = (int(moving[-1]) + 1) * dt if moving.size else 0.0
    lower = float(np.max(np.abs(path[-1] - path[0]), initial=0.0)) / speed
    return {
        "motion_s": motion,
        "lower_bound_s": lower,
        "ratio": motion / lower if lower > 0 else float("nan"),
    }


def run_kaiju(ck, layout, model, start_deg, mode, seed, settings, dt, verify_paths) -> dict:
    """One kaiju planner on one field, with completeness and motion numbers."""
    out = kf.plan_kaiju(ck, layout, start_deg, mode, seed, settings)
    path = out.pop("path_deg")
    at_fold = out.pop("at_fold")
    row = {
        **out,
        "completeness": float(at_fold.mean()),
        "failed": int((~at_fold).sum()),
        "beta_max_deg": float(path[..., 1].max()),
        **motion_stats(path, dt, settings.ang_step / dt),
    }
    if verify_paths:
        from astrobot_mnf.collision import verify

        arr = layout.arrays
        ihat = np.array([kf.kaiju_frame(o)[0] for o in arr.orientation.tolist()])
        ours = kf.kaiju_path_to_ours(path, ihat, arr.orientation)
        rep = verify(model, ours)
        row["verified_collisions"] = rep.n_collisions
        row["verified_min_clearance_mm"] = rep.min_clearance
        # kaiju checks robot pairs at its samples only (with a margin); where do ours hit?
        row["verified_between_samples"] = sum(c.time > c.step for c in rep.collisions)
    return row


def run_ours(model, layout, start_deg, seed, config) -> dict:
    """``plan_field`` on one field; ``wall_s`` is its own (planning + verification)."""
    from astrobot_mnf.coordination import plan_field
    from astrobot_mnf.targets import assign_targets

    assignment = assign_targets(model, targets_from_kaiju(layout, start_deg, seed))
    c0 = time.process_time()
    res = plan_field(model, assignment, dataclasses.replace(config, seed=int(seed)))
    cpu = time.process_time() - c0
    return {
        "wall_s": res.wall_s,
        "cpu_s": cpu,
        "completeness": res.completeness,
        "failed": int(res.failed.size),
        "rejected": len(assignment.problems),
        "collisions": int(res.collisions),
        "steps": res.steps,
        "motion_time_s": res.motion_time_s,
        **motion_stats(res.paths, config.dt, np.radians(config.speed_deg_s)),
    }


def run_layout(ck, name, args, settings, config) -> dict:
    """Every field of one layout, the three planners interleaved."""
    from astrobot_mnf.collision import CollisionModel

    layout = resolve_layout(name)
    kf.check_layout(layout)
    model = CollisionModel(layout)
    fields = []
    for k in range(args.fields):
        seed = args.seed + k
        start = kf.draw_targets(ck, layout, seed, settings)
        row = {"seed": seed}
        order = PLANNERS if k % 2 == 0 else PLANNERS[::-1]
        for planner in order:
            if planner == "ours":
                row[planner] = run_ours(model, layout, start, seed, config)
            else:
                row[planner] = run_kaiju(
                    ck, layout, model, start, planner, seed, settings, config.dt, args.verify_kaiju
                )
        row["ratio_ours_greedy"] = row["ours"]["wall_s"] / row["greedy"]["wall_s"]
        row["ratio_ours_greedy_stop"] = row["ours"]["wall_s"] / row["greedy-stop"]["wall_s"]
        row["cpu_ratio_ours_greedy"] = row["ours"]["cpu_s"] / row["greedy"]["cpu_s"]
        row["cpu_ratio_ours_greedy_stop"] = row["ours"]["cpu_s"] / row["greedy-stop"]["cpu_s"]
        row["order"] = list(order)
        print_field(name, row, flush=True)
        fields.append(row)
    return {
        "layout": name,
        "robots": layout.n_robots,
        "obstacles": len(layout.obstacles),
        "fields": fields,
        "summary": summarize(fields),
    }


def summarize(fields: list[dict]) -> dict:
    """Medians of wall and ratio, completeness, complete fields, motion / bound."""
    out = {
        key + "_median": float(np.median([f[key] for f in fields]))
        for key in (
            "ratio_ours_greedy",
            "ratio_ours_greedy_stop",
            "cpu_ratio_ours_greedy",
            "cpu_ratio_ours_greedy_stop",
        )
    }
    for p in PLANNERS:
        rows = [f[p] for f in fields]
        comp = np.array([r["completeness"] for r in rows])
        done = [r["ratio"] for r in rows if r["completeness"] == 1.0]
        coll = [r.get("collisions", r.get("collisions_end", 0)) for r in rows]
        out[p] = {
            "wall_s_median": float(np.median([r["wall_s"] for r in rows])),
            "cpu_s_median": float(np.median([r["cpu_s"] for r in rows])),
            "completeness_mean": float(comp.mean()),
            "completeness_min": float(comp.min()),
            "fields_complete": int(np.sum(comp == 1.0)),
            "robots_failed": int(sum(r["failed"] for r in rows)),
            "collisions": int(sum(coll)),
            "motion_ratio_median_complete": float(np.median(done)) if done else float("nan"),
        }
        if rows and "verified_collisions" in rows[0]:
            out[p]["verified_collisions"] = int(sum(r["verified_collisions"] for r in rows))
    return out


HEAD = (
    f"{'layout':12s} {'seed':>4s} | {'wall G':>6s} {'Gs':>5s} {'M':>5s} {'ours':>5s} | "
    f"{'ours/G':>6s} {'/Gs':>5s} | {'cpu o/G':>7s} {'/Gs':>5s} | "
    f"{'compl G':>7s} {'Gs':>7s} {'M':>7s} {'ours':>7s} | "
    f"{'mot/LB G':>8s} {'M':>5s} {'ours':>5s} | coll G/Gs/M/ours"
)


def _pct(x: float) -> str:
    return f"{100 * x:6.2f}%"


def print_field(name: str, row: dict, flush: bool = False) -> None:
    """One table line per field (G greedy, Gs greedy-stop, M MDP)."""
    g, gs, m, o = (row[p] for p in PLANNERS)
    coll = [str(r.get("verified_collisions", r["collisions_end"])) for r in (g, gs, m)]
    print(
        f"{name:12s} {row['seed']:4d} | {g['wall_s']:6.2f} {gs['wall_s']:5.2f} "
        f"{m['wall_s']:5.2f} {o['wall_s']:5.2f} | {row['ratio_ours_greedy']:6.2f} "
        f"{row['ratio_ours_greedy_stop']:5.2f} | {row['cpu_ratio_ours_greedy']:7.2f} "
        f"{row['cpu_ratio_ours_greedy_stop']:5.2f} | {_pct(g['completeness'])} "
        f"{_pct(gs['completeness'])} {_pct(m['completeness'])} {_pct(o['completeness'])} | "
        f"{g['ratio']:8.2f} {m['ratio']:5.2f} {o['ratio']:5.2f} | "
        f"{'/'.join(coll)}/{o['collisions']}",
        flush=flush,
    )


def print_summary(res: dict) -> None:
    """Per-layout summary lines."""
    s = res["summary"]
    n = len(res["fields"])
    print(
        f"{res['layout']}: {res['robots']} robots, {res['obstacles']} obstacles, {n} fields; "
        f"median ours/greedy wall {s['ratio_ours_greedy_median']:.2f}, "
        f"ours/greedy-stop {s['ratio_ours_greedy_stop_median']:.2f}; CPU time: ours/greedy "
        f"{s['cpu_ratio_ours_greedy_median']:.2f}, ours/greedy-stop "
        f"{s['cpu_ratio_ours_greedy_stop_median']:.2f}"
    )
    for p in PLANNERS:
        q = s[p]
        print(
            f"  {p:11s} median wall {q['wall_s_median']:.2f} s, CPU {q['cpu_s_median']:.2f} s"
            f" | completeness mean "
            f"{_pct(q['completeness_mean'])} min {_pct(q['completeness_min'])} | complete "
            f"{q['fields_complete']}/{n} | robots failed {q['robots_failed']} | "
            f"motion/LB median (complete fields) {q['motion_ratio_median_complete']:.2f} | "
            f"collisions {q.get('verified_collisions', q['collisions'])}"
        )


def settings_text(settings, config, verify_kaiju: bool) -> str:
    """The settings line printed above the table."""
    return (
        f"kaiju: RobotGrid(angStep={settings.ang_step}), collision buffer = capsule radius, "
        f"fiducial buffer = fiducial radius, greedy = pathGenGreedy() (kaiju's default "
        f"stopIfDeadlock=False), greedy-stop = pathGenGreedy(stopIfDeadlock=True), "
        f"mdp = pathGenMDP(greed={settings.greed}, "
        f"phobia={settings.phobia}), targets -> fold; ours: RunConfig defaults "
        f"(speed {config.speed_deg_s} deg/s, step {config.step_deg} deg, {config.method}, "
        f"{config.direction}), seed = field seed. Motion of all three at "
        f"{config.speed_deg_s} deg/s, {config.step_deg} deg per step. Collisions: kaiju's "
        + ("paths verified by our engine" if verify_kaiju else "getNCollisions() at the end")
        + "; ours verified."
    )


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kaiju-path", default=os.environ.get("KAIJU_PATH", ".peers/kaiju"))
    p.add_argument("--fields", type=int, default=10, help="fields per layout (default 10)")
    p.add_argument("--layouts", default="hex500,sdss-v-like", help="comma-separated")
    p.add_argument("--seed", type=int, default=0, help="first field seed (default 0)")
    p.add_argument("--verify-kaiju", action="store_true", help="verify kaiju paths with ours")
    p.add_argument("--json", help="write every number to this JSON file")
    args = p.parse_args(argv)
    if args.fields < 1:
        raise InputError(f"--fields: must be >= 1, got {args.fields}")
    if args.seed < 0:
        raise InputError(f"--seed: must be >= 0, got {args.seed}")
    args.layouts = [s.strip() for s in args.layouts.split(",") if s.strip()]
    if not args.layouts:
        raise InputError("--layouts: give at least one layout")
    return args


def tree_state() -> str:
    """``git describe --always --dirty`` of the checkout measured (the tree is shared)."""
    import subprocess

    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"


def write_json(path: str, doc: dict) -> None:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")


def main(argv=None) -> int:
    from astrobot_mnf.coordination import RunConfig

    try:
        args = parse_args(argv)
        ck, where = kf.load_kaiju(args.kaiju_path)
        if ck is None:
            print(f"bench_vs_kaiju: skipped: {where}")
            if args.json:
                write_json(args.json, {"argv": sys.argv, "skipped": where})
            return 0
        settings, config = kf.KaijuSettings(), RunConfig()
        print(f"kaiju from {where}; this tree: {tree_state()}")
        print(settings_text(settings, config, args.verify_kaiju))
        print(NOTE)
        print(HEAD)
        print("-" * len(HEAD))
        results = [run_layout(ck, name, args, settings, config) for name in args.layouts]
    except InputError as exc:
        print(f"bench_vs_kaiju: {exc}", file=sys.stderr)
        return 2
    for res in results:
        print_summary(res)
    if args.json:
        write_json(
            args.json,
            {
                "argv": sys.argv,
                "kaiju": where,
                "tree": tree_state(),
                "settings": {"kaiju": dataclasses.asdict(settings), "ours": config.to_dict()},
                "note": NOTE,
                "results": results,
            },
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
