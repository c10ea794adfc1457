#!/usr/bin/env python
"""Benchmark direct reconfiguration (A -> B) and recovery from a stalled robot.

**Transitions.** Pair ``S`` of a layout draws field A from ``seeds.field_seed(S, 0)``
and field B from ``seeds.field_seed(S, 1)`` (the pairs of ``batch --transitions
--seed S``). Both plans start where field A's plan from the fold ends (what the
instrument stands in; a robot whose A target is boxed in stands elsewhere, and the
direct plan from A's targets themselves is run too, ``raw_*``). Each pair is planned
directly (``plan_direct``), its controller
trajectories exported and verified (``build_trajectories``), and A -> fold -> B
(``plan_transition``); the order of the two plans alternates from pair to pair.

**Recovery.** Run ``S`` plans the random field of seed ``S`` from the fold, stalls a
random moving robot at a random time inside its motion (``seeds.generator(S)``),
re-plans from the configuration at that time (``plan_recovery``) and, for comparison,
plans the same targets from the fold with the same robot stalled at the same angles
(``plan_field`` on the stalled layout; impossible when the folded robots touch the
stalled one, counted apart).

Example (the tables in docs/performance.md)::

    python scripts/bench_reconfigure.py --pairs 20 --runs 20 --json bench-results/reconfigure.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import astrobot_mnf as am
from astrobot_mnf import seeds
from astrobot_mnf.atomic import write_text_atomic
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.pairs import robots_in_collision
from astrobot_mnf.coordination import RunConfig, field_stance, plan_field, plan_transition
from astrobot_mnf.coordination.reconfigure import plan_direct
from astrobot_mnf.coordination.recovery import (
    configuration_at,
    outcome_targets,
    plan_recovery,
    stall_robots,
)
from astrobot_mnf.targets import assign_targets, random_targets
from astrobot_mnf.trajectories import build_trajectories
from astrobot_mnf.trajectories.timing import lower_bound_s


def transition_row(model, s: int, config: RunConfig) -> dict:
    """Direct and via-fold plans of pair ``s``, interleaved (order alternates).

    Both start where the instrument stands in field A: the end of field A's plan from
    the fold (a robot whose A target cannot be reached from the fold stands where
    that plan leaves it; ``plan_transition`` starts it there too). Where that differs
    from A's targets the direct plan from the targets themselves is run as well
    (``raw_*``: its trapped robots are proven unreachable, ``start_boxed_in``).
    """
    a, b = (assign_targets(model, random_targets(model, seeds.field_seed(s, k))) for k in (0, 1))
    cfg = RunConfig.from_dict({**config.to_dict(), "seed": s})
    stand = field_stance(model, a, cfg)
    runs = {}
    for name in ("direct", "via")[:: 1 if s % 2 == 0 else -1]:
        t0 = time.perf_counter()
        if name == "direct":
            runs[name] = plan_direct(model, stand, b, cfg)
        else:
            runs[name] = plan_transition(model, a, b, cfg)
        runs[name].wall_s = time.perf_counter() - t0
    d, v = runs["direct"], runs["via"]
    raw = {}
    if np.any(stand != a.angles):
        r = plan_direct(model, a.angles, b, cfg)
        raw = {"raw_completeness": r.completeness, "raw_collisions": r.collisions,
               "raw_motion_s": r.motion_time_s,
               "raw_start_boxed_in": sorted(r.strategy.get("start_boxed_in", {}))}  # fmt: skip
    traj, via_traj = build_trajectories(d, model), build_trajectories(v, model)
    return {
        "pair": s,
        "direct_completeness": d.completeness,
        "direct_collisions": d.collisions,
        "direct_motion_s": d.motion_time_s,
        "direct_round": d.strategy["round"],
        "direct_tried": d.strategy["tried"],
        "trajectories_verified": bool(traj.report["verified"]),
        "trajectories_motion_s": traj.report["motion_time_s"],
        "via_completeness": v.completeness,
        # plan_transition starts the robots its fold -> A plan cannot place folded
        "via_start_reached": v.strategy["start_reached"],
        "via_start_targets": v.strategy["start_targets"],
        "via_collisions": v.collisions,
        "via_motion_s": v.motion_time_s,
        "via_trajectories_motion_s": via_traj.report["motion_time_s"],
        "lower_bound_s": lower_bound_s(stand, b.angles, cfg.speed_deg_s),
        "ratio": d.motion_time_s / v.motion_time_s,
        "direct_wall_s": d.wall_s,
        "via_wall_s": v.wall_s,
        "start_is_targets": bool(np.all(stand == a.angles)),
        **raw,
    }


def recovery_row(layout, s: int, config: RunConfig) -> dict:
    """Run ``s``: plan, stall a random moving robot at a random time, recover."""
    cfg = RunConfig.from_dict({**config.to_dict(), "seed": s})
    plan = am.plan(layout, am.random_targets(layout, s), cfg)
    rng = seeds.generator(s)
    t = float(rng.uniform(0.05, 0.95) * plan.motion_time_s)
    q = configuration_at(plan, t)
    moving = np.flatnonzero(np.any(plan.paths[0] != plan.paths[-1], axis=1))
    k = int(rng.choice(moving))
    rid = int(layout.arrays.ids[k])
    rec = plan_recovery(plan, [rid], at_time=t, config=cfg)
    # the same targets from the fold, the robot stalled at the same angles
    model = CollisionModel(stall_robots(layout, q, [rid]), buffer=cfg.buffer_mm)
    goal = assign_targets(model, outcome_targets(plan))
    fold_free = not robots_in_collision(model, model.arrays.parked).any()
    fresh = plan_field(model, goal, cfg) if fold_free else None
    return {
        "run": s,
        "stalled": rid,
        "at_time_s": t,
        "targets_before": int(plan.has_target.sum()),
        "recovery_targets": int(rec.has_target.sum()),
        "recovery_reached": int((rec.reached & rec.has_target).sum()),
        "recovery_collisions": rec.collisions,
        "recovery_round": rec.strategy["round"],
        "fresh_from_fold_reached": None if fresh is None else int(fresh.reached.sum()),
        "fresh_collisions": None if fresh is None else fresh.collisions,
        "recovery_motion_s": rec.motion_time_s,
    }


def _median(rows, key):
    return float(np.median([r[key] for r in rows]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layouts", nargs="+", default=["sdss-v-like", "sdss-v-wok"])
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    config = RunConfig()
    out = {"layouts": {}}
    for name in args.layouts:
        layout = am.load_layout(name)
        model = CollisionModel(layout, buffer=config.buffer_mm)
        rows = []
        for s in range(args.pairs):
            rows.append(transition_row(model, s, config))
            print(f"  {name} pair {s}:", json.dumps(rows[-1]), flush=True)  # progress
        recs = [recovery_row(layout, s, config) for s in range(args.runs)]
        out["layouts"][name] = {"transitions": rows, "recovery": recs}
        done = sum(r["direct_completeness"] >= 1.0 for r in rows)
        raw = [r for r in rows if not r["start_is_targets"]]
        print(
            f"{name}: from field A's targets themselves ({len(raw)} pairs differ): "
            + ", ".join(
                f"pair {r['pair']} {r['raw_completeness']:.4f} (proven trapped: "
                f"{r['raw_start_boxed_in']})"
                for r in raw
            )  # fmt: skip
        )
        print(
            f"{name}: direct complete {done}/{len(rows)}, collisions "
            f"{sum(r['direct_collisions'] for r in rows)}, trajectories verified "
            f"{sum(r['trajectories_verified'] for r in rows)}/{len(rows)}; median motion "
            f"direct {_median(rows, 'direct_motion_s'):.1f} s, via fold "
            f"{_median(rows, 'via_motion_s'):.1f} s, ratio {_median(rows, 'ratio'):.2f}, "
            f"lower bound {_median(rows, 'lower_bound_s'):.1f} s; exported trajectories "
            f"{_median(rows, 'trajectories_motion_s'):.1f} s vs "
            f"{_median(rows, 'via_trajectories_motion_s'):.1f} s"
        )
        for r in rows:
            print("  pair", json.dumps(r))
        print(
            f"{name} recovery: reached {sum(r['recovery_reached'] for r in recs)} of "
            f"{sum(r['targets_before'] for r in recs)} targets, collisions "
            f"{sum(r['recovery_collisions'] for r in recs)}"
        )
        for r in recs:
            print("  run", json.dumps(r))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomic(args.json, json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
