"""Each step's proposed move of every robot: the descent direction at full joint speed.

The direction is the negative, preconditioned potential gradient with the components
that push a joint past its limit dropped, scaled so the faster joint moves one full
step; robots in an escape manoeuvre take their escape move instead, and a robot within
one step of its goal steps onto it. The proposal is clipped to the joint limits.

:func:`propose` is the numpy reference; :func:`~astrobot_mnf.coordination.direction_compiled.
propose_compiled` the same arithmetic in one compiled pass (numba).
"""

from __future__ import annotations

import numpy as np


def propose(q, grad, precond, lower, upper, goals, step_max, moving, escaping, esc_dir):
    """Proposed configuration (N, 2) of one step (rows of non-moving robots stay at ``q``).

    Parameters
    ----------
    q, grad, goals, lower, upper : ndarray, shape (N, 2)
        Configuration, potential gradient, goals and joint limits (rad).
    precond : ndarray, shape (2,)
        Multipliers of the alpha and beta components of the negative gradient.
    step_max : float
        Largest joint move per step (rad).
    moving, escaping : ndarray of bool, shape (N,)
        Robots that move; robots in an escape manoeuvre (their move is ``esc_dir``).
    esc_dir : ndarray, shape (N, 2)
        Escape moves.
    """
    d = -grad * precond
    # a joint at its limit cannot follow a push beyond it: drop that component
    # before normalising, so the free joint moves at full speed
    d[((q <= lower) & (d < 0)) | ((q >= upper) & (d > 0))] = 0.0
    size = np.abs(d).max(axis=1)
    # full joint speed along the descent direction (the speed limit is the clip)
    d *= (step_max / np.where(size > 0, size, np.inf))[:, None]
    on = moving & escaping
    d[on] = esc_dir[on]
    rem = goals - q
    near = moving & (np.abs(rem).max(axis=1) <= step_max)
    d[near] = rem[near]
    return np.where(moving[:, None], np.clip(q + d, lower, upper), q)
