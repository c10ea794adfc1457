"""What the batch report says, computed from a batch file (no drawing here).

Per field: whether it was complete and, if not, which robots failed, why, which
neighbours blocked them and the command that plans that field alone. Per robot: when
it starts moving and how long it moves, in the played-back time of its field. Per
field and time: the fraction of the targeted robots that have started, that are on
target and (with kept paths) how much of their joint travel they have done.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from astrobot_mnf.viz.report_repro import config_overrides, reproduce_command

#: Points of the common time grid of the completeness-versus-time curves.
GRID_POINTS = 241


@dataclass
class Timeline:
    """Per-field state fractions on a common time grid (rows: fields).

    Attributes
    ----------
    t_s : ndarray, shape (G,)
        Time since the start of the motion, seconds.
    on_target, started : ndarray, shape (F, G)
        Fraction of the targeted robots on their target (they have made their last
        move and reached it) and that have started moving.
    travel : ndarray, shape (F', G)
        Mean fraction of their joint travel the targeted robots have done (fields
        with kept paths only; F' may be 0).
    """

    t_s: np.ndarray
    on_target: np.ndarray
    started: np.ndarray
    travel: np.ndarray


@dataclass
class RobotTiming:
    """Pooled per-robot times of the robots that reached their target.

    Attributes
    ----------
    start_s, moving_s, arrival_s : ndarray
        When the robot starts moving, how long from its start to its arrival, and
        when it arrives (seconds of its field's played-back motion).
    at_end : int
        How many of them arrive in the field's last step.
    source : str
        ``"start_step"`` (stored per robot), ``"paths"`` (derived from kept paths) or
        ``""`` (neither in the file: start times unknown).
    """

    start_s: np.ndarray
    moving_s: np.ndarray
    arrival_s: np.ndarray
    at_end: int
    source: str


@dataclass
class BatchFacts:
    """Everything the report writes, gathered in one pass over the fields."""

    incomplete: list = field(default_factory=list)
    timing: RobotTiming | None = None
    timeline: Timeline | None = None


def _cat(xs) -> np.ndarray:
    return np.concatenate(xs) if xs else np.zeros(0)


def _dt(summary: dict, i: int, config: dict) -> float:
    """Seconds per step of field ``i``: its motion time over its steps, else (no step,
    or a motion time that is not a finite number >= 0) the configured step over the
    speed, else the defaults' 1 deg at 30 deg/s."""
    steps, motion = int(summary["steps"][i]), float(summary["motion_time_s"][i])
    if steps > 0 and math.isfinite(motion) and motion >= 0:
        return motion / steps
    step, speed = config.get("step_deg", 1.0), config.get("speed_deg_s", 30.0)
    ok = all(isinstance(v, int | float) and math.isfinite(v) and v > 0 for v in (step, speed))
    return float(step) / float(speed) if ok else 1.0 / 30.0


def start_steps(data: dict) -> tuple[np.ndarray | None, str]:
    """Per-robot start steps of a field and where they came from.

    ``start_step`` when the file stores it; otherwise derived from ``paths`` the way
    ``FieldOutcome.start_step`` does; otherwise ``(None, "")``.
    """
    if "start_step" in data:
        return np.asarray(data["start_step"], dtype=np.int64), "start_step"
    if "paths" in data:
        p = np.asarray(data["paths"])
        moved = np.any(p != p[0], axis=2)
        return np.where(moved.any(axis=0), np.argmax(moved, axis=0) - 1, -1), "paths"
    return None, ""


def _fractions(times: np.ndarray, grid: np.ndarray, n: int) -> np.ndarray:
    """Fraction of ``n`` robots whose event time is <= each grid time."""
    return np.searchsorted(np.sort(times), grid, side="right") / max(n, 1)


def _travel_curve(data: dict, targeted: np.ndarray, grid: np.ndarray, dt: float) -> np.ndarray:
    """Mean over the targeted robots of the fraction of their joint travel done.

    Per robot ``1 - d(t) / d(0)`` with ``d`` the larger joint distance to the target
    (alpha wrapped), clipped to [0, 1]; a robot that never moves contributes 0.
    """
    p = np.asarray(data["paths"], dtype=float)[:, targeted]  # (T+1, n, 2) deg
    d = np.abs(p - np.asarray(data["target_angles"], dtype=float)[targeted]) % 360.0
    d = np.minimum(d, 360.0 - d).max(axis=2)  # (T+1, n)
    d0 = np.where(d[0] > 0, d[0], 1.0)
    done = np.clip(1.0 - d / d0, 0.0, 1.0).mean(axis=1)
    idx = np.clip(np.floor(grid / dt + 1e-9).astype(int), 0, len(p) - 1)
    return done[idx]


def failed_robots(data: dict) -> list[dict]:
    """Failed robots of a field: ``[{"robot", "reason", "blocking"}, ...]``."""
    failed = np.flatnonzero(np.asarray(data["has_target"]) & ~np.asarray(data["reached"]))
    ids, reasons, blocking = data["robot_ids"], data["failure"], data["blocking"]
    return [
        {
            "robot": int(ids[i]),
            "reason": str(reasons[i]) or "unknown",
            "blocking": [int(b) for b in np.atleast_1d(blocking[i]) if b >= 0],
        }
        for i in failed
    ]


def collect(batch, layout_arg: str) -> BatchFacts:
    """Read every finished field of ``batch`` once and compute the report's facts.

    Parameters
    ----------
    batch : astrobot_mnf.store.batch_read.Batch
        From :func:`~astrobot_mnf.store.batch_read.load_batch`.
    layout_arg : str
        The ``LAYOUT`` argument of the reproduce commands.

    Returns
    -------
    BatchFacts
    """
    s = batch.summary
    config = batch.attrs.get("spec", {}).get("config", {})
    n = len(s["job"])
    dts = np.array([_dt(s, i, config) for i in range(n)])
    grid = np.linspace(0.0, float(np.max(s["steps"] * dts)) if n else 0.0, GRID_POINTS)
    facts = BatchFacts()
    starts, moving, arrivals, sources, at_end = [], [], [], set(), 0
    on_rows, start_rows, travel_rows = [], [], []
    for i, job in enumerate(s["job"]):
        data = batch.field(int(job))
        targeted = np.asarray(data["has_target"], dtype=bool)
        reached = np.asarray(data["reached"], dtype=bool) & targeted
        conv = np.asarray(data["convergence_step"], dtype=np.int64)
        dt, ntg = dts[i], int(targeted.sum())
        on_rows.append(_fractions(conv[reached] * dt, grid, ntg))
        at_end += int(np.count_nonzero(conv[reached] == int(s["steps"][i])))
        arrivals.append(conv[reached] * dt)
        st, src = start_steps(data)
        sources.add(src)
        if st is not None:
            began = targeted & (st >= 0)
            start_rows.append(_fractions(st[began] * dt, grid, ntg))
            starts.append(np.maximum(st[reached], 0) * dt)
            moving.append((conv[reached] - np.maximum(st[reached], 0)) * dt)
        if "paths" in data and ntg:
            travel_rows.append(_travel_curve(data, targeted, grid, dt))
        if not (float(s["completeness"][i]) >= 1.0):
            facts.incomplete.append(_incomplete_entry(batch, i, data, config, layout_arg))
    source = "" if "" in sources else ("paths" if "paths" in sources else "start_step")
    facts.timing = RobotTiming(
        start_s=_cat(starts) if source else np.zeros(0),
        moving_s=_cat(moving) if source else np.zeros(0),
        arrival_s=_cat(arrivals),
        at_end=at_end,
        source=source,
    )
    facts.timeline = Timeline(
        t_s=grid,
        on_target=np.array(on_rows).reshape(n, GRID_POINTS),
        started=np.array(start_rows).reshape(-1, GRID_POINTS)
        if source
        else np.zeros((0, GRID_POINTS)),
        travel=np.array(travel_rows).reshape(-1, GRID_POINTS),
    )
    return facts


def _incomplete_entry(batch, i: int, data: dict, config: dict, layout_arg: str) -> dict:
    s = batch.summary
    params = {name: s[f"param_{name}"][i].item() for name in batch.sweep_names}
    params = {k: (v if not isinstance(v, bytes) else v.decode()) for k, v in params.items()}
    # The swept values as the batch planned them: the field group's own record.
    params = dict(data.get("params", params))
    targets = str(s["targets_file"][i])
    c = float(s["completeness"][i])
    return {
        "job": int(s["job"][i]),
        "field": int(s["field"][i]),
        "combo": int(s["combo"][i]),
        "seed": int(s["seed"][i]),
        "targets_file": targets,
        "params": params,
        "completeness": c if np.isfinite(c) else None,
        "reached": int(s["reached"][i]),
        "targets": int(s["targets"][i]),
        "failed": failed_robots(data),
        "command": reproduce_command(
            layout_arg, int(s["seed"][i]), targets, config_overrides(config, params)
        ),
    }
