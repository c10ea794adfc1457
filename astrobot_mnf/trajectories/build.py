"""From a planned field to exported, verified trajectories (the whole chain).

:func:`build_trajectories` runs: optional shortening (:mod:`.shortcut`) -> per-joint
RDP simplification within the tolerance (:mod:`.simplify`) -> sampling at the union
of all knot times (:mod:`.sampling`) -> ``verify`` of exactly that motion -> timing
checks (:mod:`.timing`). If ``verify`` finds a contact, the robots involved are
simplified again with a quarter of their tolerance (then exactly, tolerance 0) and
the field is verified again; if the shortened field still fails, the raw plan is
used instead. What is reported is always the verification of the knots exported.
"""

from __future__ import annotations

import time

import numpy as np

from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.collision.cache import collision_model
from astrobot_mnf.errors import InputError
from astrobot_mnf.trajectories.export import Trajectories
from astrobot_mnf.trajectories.sampling import sample_knots
from astrobot_mnf.trajectories.shortcut import ShortenConfig, parked_field, shorten
from astrobot_mnf.trajectories.simplify import TOLERANCE_DEG, simplify_field
from astrobot_mnf.trajectories.timing import (
    check_timing,
    grid_times,
    lower_bound_s,
    robot_limits,
    within_speed_limits,
)
from astrobot_mnf.validation import positive

#: Rounds of tightening the tolerance of colliding robots before giving up.
REPAIR_ROUNDS = 4


def build_trajectories(
    outcome,
    model: CollisionModel | None = None,
    *,
    tolerance_deg: float = TOLERANCE_DEG,
    shorten_motion: bool = True,
    accel_deg_s2: float | None = None,
    shorten_config: ShortenConfig | None = None,
) -> Trajectories:
    """Simplified, timed and verified trajectories of a planned astrobot field.

    Parameters
    ----------
    outcome : FieldOutcome
        A planned field (with ``layout`` and ``config``).
    model : CollisionModel, optional
        Its collision model; default the cached one of ``outcome.layout``.
    tolerance_deg : float
        Largest deviation of any exported joint from the verified dense motion, at
        any time (deg, >= 0).
    shorten_motion : bool
        Re-time and shortcut the plan first (:func:`.shortcut.shorten`).
    accel_deg_s2 : float, optional
        Joint acceleration limit: checked with the blend model of :mod:`.timing`,
        and verification adds the largest blend deviation to the collision buffer;
        default the config's ``accel_deg_s2``. A robot of the layout with its own
        ``accel_deg_s2`` (or joint speeds) is timed and checked with those
        (:func:`.timing.robot_limits`).
    shorten_config : ShortenConfig, optional

    Returns
    -------
    Trajectories
        Knots of the online robots and ``report`` (see ``docs/trajectories.md``).
    """
    positive("tolerance_deg", tolerance_deg, strict=False)
    t0 = time.perf_counter()
    cfg = outcome.config
    if outcome.layout is None or cfg is None:
        raise InputError("trajectories: the outcome needs its layout and config")
    if model is None:
        model = collision_model(outcome.layout, cfg.buffer_mm)
    step, dt = np.radians(cfg.step_deg), float(outcome.dt)
    if accel_deg_s2 is None:
        accel_deg_s2 = cfg.accel_deg_s2
    speeds, accel_deg_s2 = robot_limits(model.layout, cfg.joint_speeds_deg_s, accel_deg_s2)
    raw = parked_field(model, outcome.paths)
    info = {}
    grids = [raw]
    if shorten_motion:
        sh = shorten(model, raw, step, dt, shorten_config)
        info = sh.to_dict()
        grids = [sh.paths, raw] if sh.steps_after < sh.steps_before else [raw]
    for grid in grids:  # the shortened field first; the raw plan if it cannot be certified
        limits = (speeds, cfg)
        knots, rep, tol = _certified_knots(model, grid, dt, tolerance_deg, accel_deg_s2, limits)
        if rep["verify"].ok:
            break
    online = model.online
    lb = lower_bound_s(raw[0], raw[-1], speeds, accel_deg_s2)
    motion = float(knots[0][0][-1, 0]) if knots else 0.0
    raw_motion = float(grid_times(raw, dt, speeds, cfg.speed_deg_s)[0][-1])
    report = _report(knots, online, rep, tol, tolerance_deg, motion, lb, raw_motion)
    report["shortened"] = bool(shorten_motion and grid is not raw)
    report["shorten"] = info
    report["export_wall_s"] = time.perf_counter() - t0
    ids = np.asarray(outcome.robot_ids)[online]
    return Trajectories(ids, [k for k, on in zip(knots, online, strict=True) if on], report)


def _knots(times, grid, idx) -> list:
    return [
        [np.stack([times[ix], grid[ix, i, j]], 1) for j, ix in enumerate(r)]
        for i, r in enumerate(idx)
    ]


def _certified_knots(model, grid, dt, tolerance_deg, accel, limits):
    """Knots of ``grid`` within the tolerance, tightened where ``verify`` objects."""
    speeds, cfg = limits
    times, keep = grid_times(grid, dt, speeds, cfg.speed_deg_s)
    if len(keep) < len(grid):  # a copy only where samples were dropped (large fields)
        grid = grid[keep]
    tol = np.full(model.n_robots, np.radians(tolerance_deg))
    vmodel, extra = model, 0.0
    ids = model.arrays.ids
    for rnd in range(REPAIR_ROUNDS + 2):
        knots = _knots(times, grid, simplify_field(times, grid, tol))
        timing = check_timing(knots, speeds, accel)
        if accel is not None and rnd == 0:
            extra = _blend_buffer(model, timing.max_blend_deviation_deg)
            if extra > 0:
                vmodel = collision_model(model.layout, model.buffer + extra)
        _, traj = sample_knots(knots)
        rep = verify(vmodel, traj)
        if rep.ok or rnd > REPAIR_ROUNDS:
            break
        hit = {c.robot for c in rep.collisions} | {
            c.other for c in rep.collisions if c.kind == "robot-robot"
        }
        rows = np.flatnonzero(np.isin(ids, list(hit)))
        tol[rows] = 0.0 if rnd >= REPAIR_ROUNDS - 1 else tol[rows] / 4
    return knots, {"verify": rep, "timing": timing, "rounds": rnd, "extra_buffer": extra}, tol


def _blend_buffer(model, dev_deg: float) -> float:
    """Extra buffer (mm) covering a joint deviation of ``dev_deg`` on both joints."""
    dev = np.radians(dev_deg)
    return float((dev * (model.reach_alpha + model.reach_beta)).max(initial=0.0))


def _stats(x) -> dict:
    x = np.asarray(x)
    return {"median": float(np.median(x)), "max": int(x.max())} if x.size else {}


def _report(knots, online, rep, tol, tolerance_deg, motion, lb, raw_motion) -> dict:
    v, timing = rep["verify"], rep["timing"]
    per_joint = [len(k) for robot, on in zip(knots, online, strict=True) if on for k in robot]
    per_robot = [sum(len(k) for k in robot) for robot, on in zip(knots, online, strict=True) if on]
    return {
        "robots": int(online.sum()),
        "tolerance_deg": float(tolerance_deg),
        "tightened_robots": int((tol < np.radians(tolerance_deg) - 1e-15).sum()),
        "repair_rounds": int(rep["rounds"]),
        "points_per_joint": _stats(per_joint),
        "points_per_robot": _stats(per_robot),
        "motion_time_s": motion,
        "raw_motion_time_s": float(raw_motion),
        "lower_bound_s": lb,
        "ratio": motion / lb if lb > 0 else None,
        "raw_ratio": raw_motion / lb if lb > 0 else None,
        "verified": bool(v.ok),
        "collisions": int(v.n_collisions),
        "min_clearance_mm": float(v.min_clearance) if np.isfinite(v.min_clearance) else None,
        "extra_buffer_mm": float(rep["extra_buffer"]),
        "samples_verified": int(v.n_steps),
        "timing": timing.to_dict(),
        "within_speed_limits": within_speed_limits(timing),
    }
