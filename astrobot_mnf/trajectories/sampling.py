"""Per-joint knot lists -> one sampled field that ``verify`` certifies exactly.

An exported trajectory gives each joint of each robot its own knots
``(time, angle)``; between knots the joint moves linearly in time. ``verify``
instead reads one array of samples shared by all robots and interpolates every
joint linearly between consecutive samples. The two describe the same motion when
the samples are taken at the union of all knot times: between two consecutive
union times no joint passes a knot, so every joint is linear in time there, and
linear in time is linear in the sample parameter ``verify`` interpolates in.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.errors import InputError


def union_times(knots) -> np.ndarray:
    """Sorted union of the knot times of every joint of every robot.

    Parameters
    ----------
    knots : sequence of [alpha, beta] per robot
        Each an array (n, 2) of ``(time_s, angle_rad)`` rows.
    """
    parts = [np.asarray(k, dtype=float)[:, 0] for robot in knots for k in robot]
    if not parts:
        raise InputError("knots: no robots")
    return np.unique(np.concatenate(parts))


def sample_knots(knots, times=None) -> tuple[np.ndarray, np.ndarray]:
    """The field described by per-joint knots, sampled at ``times``.

    Parameters
    ----------
    knots : sequence of [alpha, beta] per robot
        Each an array (n, 2) of ``(time_s, angle_rad)`` rows with strictly
        increasing times; before its first and after its last knot a joint holds
        still.
    times : array_like, optional
        Sample times; default the union of all knot times (:func:`union_times`),
        which makes the result exactly the motion the knots describe.

    Returns
    -------
    times : ndarray, shape (M,)
    traj : ndarray, shape (M, N, 2)
        Angles (rad) of every robot at every time.
    """
    t = union_times(knots) if times is None else np.asarray(times, dtype=float)
    traj = np.empty((len(t), len(knots), 2))
    for i, robot in enumerate(knots):
        if len(robot) != 2:
            raise InputError(f"knots: robot {i} needs alpha and beta lists")
        for j, k in enumerate(robot):
            k = np.asarray(k, dtype=float)
            if k.ndim != 2 or k.shape[1] != 2 or len(k) == 0:
                raise InputError(f"knots: robot {i} joint {j}: expected (n, 2) rows")
            if not (np.diff(k[:, 0]) > 0).all():
                raise InputError(f"knots: robot {i} joint {j}: times not strictly increasing")
            traj[:, i, j] = np.interp(t, k[:, 0], k[:, 1])
    return t, traj
