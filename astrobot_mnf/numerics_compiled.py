"""The elementary functions of :mod:`astrobot_mnf.numerics` on one float, compiled.

The same expressions in the same order as the array forms (numba compiles no call to a
plain Python function, so they are written out again); ``tests/test_numerics.py``
checks the two forms bit for bit against each other.
"""

from __future__ import annotations

import math

import numpy as np

from astrobot_mnf.kernels import jit
from astrobot_mnf.numerics import (
    C0,
    C1,
    C2,
    C3,
    C4,
    C5,
    C6,
    C7,
    E0,
    E1,
    E2,
    E3,
    E4,
    E5,
    E6,
    E7,
    E8,
    E9,
    E10,
    E11,
    INV_LN2,
    L0,
    L1,
    L2,
    L3,
    L4,
    L5,
    L6,
    L7,
    L8,
    L9,
    LN2_HI,
    LN2_LO,
    PIO2_1,
    PIO2_2,
    PIO2_3,
    S0,
    S1,
    S2,
    S3,
    S4,
    S5,
    S6,
    S7,
    SQRT_HALF,
    TWO_OVER_PI,
)  # fmt: skip


@jit
def sincos_scalar(x):
    """``(sin x, cos x)`` of one float: :func:`sincos`'s arithmetic, for kernels."""
    k = np.floor(x * TWO_OVER_PI + 0.5)
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    s = r + (r * z) * (
        S0 + z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * (S6 + z * S7))))))
    )
    c = (1.0 - 0.5 * z) + (z * z) * (
        C0 + z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * (C6 + z * C7))))))
    )
    q = k - 4.0 * np.floor(k * 0.25)
    if q == 1.0 or q == 3.0:
        s, c = c, s
    if q >= 2.0:
        s = -s
    if q == 1.0 or q == 2.0:
        c = -c
    return s, c


@jit
def exp_scalar(x):
    """``e**x`` of one float: :func:`exp`'s arithmetic, for kernels."""
    if x != x:
        return x
    xc = min(max(x, -746.0), 710.0)
    k = np.floor(xc * INV_LN2 + 0.5)
    r = (xc - k * LN2_HI) - k * LN2_LO
    p = E0 + r * (E1 + r * (E2 + r * (E3 + r * (E4 + r * (E5 + r * (E6 + r * (E7 + r * (
        E8 + r * (E9 + r * (E10 + r * E11))))))))))  # fmt: skip
    er = 1.0 + (r + (r * r) * p)
    half = np.floor(k * 0.5)
    return math.ldexp(math.ldexp(er, int(half)), int(k - half))


@jit
def log_scalar(x):
    """Natural logarithm of one float: :func:`log`'s arithmetic, for kernels."""
    if x == 0.0:
        return -np.inf
    if not (x > 0.0) or x == np.inf:
        return x if x == np.inf else np.nan
    m, ei = math.frexp(x)
    if m < SQRT_HALF:
        m = m * 2.0
        ei -= 1
    e = float(ei)
    f = (m - 1.0) / (m + 1.0)
    g = f * f
    p = L0 + g * (L1 + g * (L2 + g * (L3 + g * (L4 + g * (L5 + g * (L6 + g * (L7 + g * (
        L8 + g * L9))))))))  # fmt: skip
    lm = 2.0 * f + (2.0 * f * g) * p
    return (e * LN2_HI + lm) + e * LN2_LO


@jit
def power_scalar(x, y):
    """``x**y`` of one float pair: :func:`power`'s arithmetic, for kernels."""
    if x > 0.0:
        return exp_scalar(y * log_scalar(x))
    if x == 0.0:
        return 0.0 if y > 0.0 else (1.0 if y == 0.0 else np.inf)
    return np.nan


@jit
def power_into(x, y, out):
    """``out[i] = x[i] ** y[i]`` (:func:`power`), compiled."""
    for i in range(len(x)):
        out[i] = power_scalar(x[i], y[i])
