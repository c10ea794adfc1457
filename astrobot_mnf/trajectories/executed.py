"""The executed motion of a planned field: its exported trajectories, as a field.

A plan (``FieldOutcome.paths``) is the planner's dense path; what the hardware runs is
the exported trajectory (:mod:`.build`: shorter, simplified, re-timed, verified as
executed). Figures, animations and the API show the executed motion through
:func:`executed_outcome`: the same outcome with ``paths`` sampled from the exported
points every ``dt`` (the last sample at the motion time exactly, a ``clock`` holding
the times), every robot of the layout included (a robot without points holds still).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from astrobot_mnf.trajectories.sampling import sample_knots


def executed_paths(outcome, traj, dt: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The exported motion of ``outcome``'s robots sampled every ``dt`` seconds.

    Parameters
    ----------
    outcome : FieldOutcome
        The planned field the trajectories were built from.
    traj : Trajectories
        Its exported trajectories (online robots, by id).
    dt : float, optional
        Sampling interval (s); default the plan's ``dt``.

    Returns
    -------
    times : ndarray, shape (K,)
        From 0 to the motion time, both included.
    paths : ndarray, shape (K, N, 2)
        Angles (rad) of every robot of the outcome.
    """
    dt = float(outcome.dt if dt is None else dt)
    end = max((float(k[-1, 0]) for robot in traj.knots for k in robot), default=0.0)
    n = int(np.ceil(end / dt - 1e-9)) if dt > 0 else 0
    times = np.r_[np.arange(n) * dt, end] if n else np.array([0.0, end])[: 1 + (end > 0)]
    paths = np.repeat(np.asarray(outcome.paths[:1], dtype=float), len(times), axis=0)
    if traj.knots:
        _, moved = sample_knots(traj.knots, times)
        rows = {int(r): i for i, r in enumerate(outcome.robot_ids)}
        paths[:, [rows[int(r)] for r in traj.robot_ids]] = moved
    return times, paths


def executed_outcome(outcome, traj):
    """``outcome`` with the executed motion as its ``paths`` (``clock``: their times).

    ``None`` for ``traj`` (nothing exported, or a refused export) gives ``outcome``.
    """
    if traj is None or not traj.report.get("verified", False):
        return outcome
    times, paths = executed_paths(outcome, traj)
    return dataclasses.replace(outcome, paths=paths, clock=times)
