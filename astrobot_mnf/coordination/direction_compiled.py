"""Each step's proposed moves in one compiled pass: :func:`direction.propose`, compiled."""

from __future__ import annotations

import numpy as np

from astrobot_mnf.kernels import jit


@jit
def propose_compiled(q, grad, precond, lower, upper, goals, step_max, moving, escaping, esc_dir):
    """:func:`~astrobot_mnf.coordination.direction.propose` in one pass (the same bits)."""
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
