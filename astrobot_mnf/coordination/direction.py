"""Each step's proposed move of every robot: the descent direction at full joint speed.

The direction is the negative, preconditioned potential gradient with the components
that push a joint past its limit dropped, scaled so the faster joint moves one full
step; robots in an escape manoeuvre take their escape move instead, and a robot within
one step of its goal steps onto it. The proposal is clipped to the joint limits.

:func:`propose` is the numpy reference; :func:`propose_compiled` the same arithmetic
in one compiled pass (numba), used when the compiled kernels are enabled.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.native import kernel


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


@kernel(
    args=(
        "f8[:, ::1] f8[:, ::1] f8[::1] f8[:, ::1] f8[:, ::1] f8[:, ::1] f8 b1[::1] "
        "b1[::1] f8[:, ::1]"
    )
)
def propose_compiled(q, grad, precond, lower, upper, goals, step_max, moving, escaping, esc_dir):
    """:func:`propose` in one compiled pass (the same result bit for bit)."""
    n = q.shape[0]
    out = q.copy()
    d = np.empty(2)
    for a in range(n):
        if not moving[a]:
            continue
        for k in range(2):
            v = -grad[a, k] * precond[k]
            if (q[a, k] <= lower[a, k] and v < 0) or (q[a, k] >= upper[a, k] and v > 0):
                v = 0.0
            d[k] = v
        size = max(abs(d[0]), abs(d[1]))
        f = step_max / (size if size > 0 else np.inf)
        d[0], d[1] = d[0] * f, d[1] * f
        if escaping[a]:
            d[0], d[1] = esc_dir[a, 0], esc_dir[a, 1]
        r0, r1 = goals[a, 0] - q[a, 0], goals[a, 1] - q[a, 1]
        if max(abs(r0), abs(r1)) <= step_max:
            d[0], d[1] = r0, r1
        for k in range(2):
            out[a, k] = min(max(q[a, k] + d[k], lower[a, k]), upper[a, k])
    return out
