"""Elementary functions that give the same bits on every CPU.

numpy evaluates ``sin``, ``cos``, ``exp``, ``log``, ``power``, ``arctan2``, ``arccos``
(and more) with SIMD code chosen at run time from the CPU's features: on a machine
with AVX-512 they come from SVML-derived loops, elsewhere from the C library, and the
two differ in the last bit for a large share of arguments. The planner's descent is
chaotic, so one last-bit difference in a target angle or a potential changes the plan
(``docs/reproducibility.md`` has the measurements). Everything on the planner's
decision path therefore calls the functions of this module instead.

They are built from operations IEEE 754 rounds exactly — ``+ - * /``, ``sqrt``,
``floor``, ``frexp``, ``ldexp`` and comparisons — in a fixed order, so numpy (whatever
SIMD width it dispatches to; the basic operations are exact in every lane) and the
compiled kernels (numba without fast-math never contracts ``a * b + c`` into an FMA)
give the same result on every machine. Accuracy is about one unit in the last place
(``tests/test_numerics.py`` measures it against the C library); speed is that of a
dozen numpy passes over the array, which the per-step path affords.

Array functions: :func:`sincos`, :func:`sin`, :func:`cos`, :func:`arctan2`,
:func:`arccos`, :func:`exp`, :func:`log`, :func:`power`, :func:`hypot`, :func:`norm`.
The compiled kernels call the same arithmetic on one float, in
:mod:`astrobot_mnf.numerics_compiled`.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

# pi to 60 digits: the reduction constants below are derived from it in exact
# rational arithmetic, so they do not depend on any float library either
_PI = Fraction("3.14159265358979323846264338327950288419716939937510582097494459")


def _split(value: Fraction, bits: int) -> tuple[float, float, float]:
    """``value`` as hi + mid + lo; hi and mid carry ``bits`` significant bits each.

    ``k * hi`` and ``k * mid`` are then exact for integers ``|k| < 2**(53 - bits)``
    (Cody and Waite's reduction).
    """
    parts = []
    rest = value
    for _ in range(2):
        e = math.frexp(float(rest))[1]
        scale = Fraction(2) ** (bits - e)
        part = Fraction(math.floor(rest * scale)) / scale
        parts.append(float(part))
        rest -= part
    parts.append(float(rest))
    return parts[0], parts[1], parts[2]


TWO_OVER_PI = float(2 / _PI)
PIO2_1, PIO2_2, PIO2_3 = _split(_PI / 2, 33)
PIO4 = float(_PI / 4)
PIO2 = float(_PI / 2)
PI = float(_PI)
# ln 2 as hi + lo; hi has 32 bits so that k * hi is exact for |k| < 2**21
_LN2 = Fraction("0.693147180559945309417232121458176568075500134360255254120680009")
LN2_HI, LN2_LO, _ = _split(_LN2, 32)
INV_LN2 = float(1 / _LN2)
TAN_PI8 = float(Fraction("0.414213562373095048801688724209698078569671875376948073176680"))


def _taylor(first: int, count: int, sign: int) -> tuple[float, ...]:
    """Coefficients ``sign (-1)^m / n!`` for n = first, first + 2, ... (count of them)."""
    return tuple(
        float(Fraction(sign * (-1) ** m, math.factorial(first + 2 * m))) for m in range(count)
    )


# sin r = r + r^3 (S0 + z S1 + ...), cos r = 1 - z/2 + z^2 (C0 + z C1 + ...), z = r^2,
# |r| <= pi/4 (1 + 2^-20): the first dropped terms are below 1e-19 relative
S0, S1, S2, S3, S4, S5, S6, S7 = _taylor(3, 8, -1)
C0, C1, C2, C3, C4, C5, C6, C7 = _taylor(4, 8, 1)
# atan v = v + v^3 (A0 + w A1 + ...), w = v^2, |v| <= tan(pi/16): v^25/25 < 4e-19
A0, A1, A2, A3, A4, A5, A6, A7, A8, A9, A10 = (
    float(Fraction((-1) ** (m + 1), 2 * m + 3)) for m in range(11)
)
# exp r = 1 + r + r^2 (E0 + r E1 + ...), |r| <= ln2/2: r^15/15! < 1e-19
E0, E1, E2, E3, E4, E5, E6, E7, E8, E9, E10, E11 = (
    float(Fraction(1, math.factorial(n))) for n in range(2, 14)
)
# log m = 2 atanh f = 2 (f + f^3 (L0 + g L1 + ...)), g = f^2, |f| <= 0.1716: f^23/23 < 1e-19
L0, L1, L2, L3, L4, L5, L6, L7, L8, L9 = (float(Fraction(1, 2 * m + 3)) for m in range(10))
SQRT_HALF = float(Fraction(7071067811865475244008443621048490392848, 10**40))


# The polynomials are written out twice, once for arrays (numpy) and once for one
# float (the kernels: numba compiles no call to a plain Python function); the two
# forms are the same expressions in the same order, and tests/test_numerics.py checks
# them bit for bit against each other.
def _reduce(x):
    """``x = k pi/2 + r``: ``(k, r)`` with ``k`` a float integer and ``|r| <~ pi/4``."""
    k = np.floor(x * TWO_OVER_PI + 0.5)
    return k, ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3


def _atan_series(v):
    w = v * v
    p = A0 + w * (A1 + w * (A2 + w * (A3 + w * (A4 + w * (A5 + w * (A6 + w * (A7 + w * (
        A8 + w * (A9 + w * A10)))))))))  # fmt: skip
    return v + (v * w) * p


# -- arrays ---------------------------------------------------------------------
def sincos(x) -> tuple[np.ndarray, np.ndarray]:
    """``(sin x, cos x)`` of an array (radians), the same bits on every CPU.

    Accurate to about one ulp for ``|x| < 1e5`` (the reduction is exact there);
    angles in this toolkit are a few turns at most.
    """
    x = np.asarray(x, dtype=float)
    k, r = _reduce(x)
    z = r * r
    s = r + (r * z) * (
        S0 + z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * (S6 + z * S7))))))
    )
    c = (1.0 - 0.5 * z) + (z * z) * (
        C0 + z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * (C6 + z * C7))))))
    )
    q = k - 4.0 * np.floor(k * 0.25)  # quadrant 0..3
    odd = (q == 1.0) | (q == 3.0)
    sin_v = np.where(odd, c, s)
    cos_v = np.where(odd, s, c)
    sin_v = np.where(q >= 2.0, -sin_v, sin_v)
    cos_v = np.where((q == 1.0) | (q == 2.0), -cos_v, cos_v)
    return sin_v, cos_v


def sin(x) -> np.ndarray:
    """``sin x`` (see :func:`sincos`)."""
    return sincos(x)[0]


def cos(x) -> np.ndarray:
    """``cos x`` (see :func:`sincos`)."""
    return sincos(x)[1]


def arctan2(y, x) -> np.ndarray:
    """``atan2(y, x)`` in ``[-pi, pi]``, the same bits on every CPU (about one ulp).

    ``arctan2(0, 0)`` is 0, as numpy's; the sign of a zero ``y`` is not read
    (``arctan2(-0.0, -1.0)`` is ``pi``).
    """
    y, x = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(x, dtype=float))
    ay, ax = np.abs(y), np.abs(x)
    swap = ay > ax
    num, den = np.where(swap, ax, ay), np.where(swap, ay, ax)
    t = num / np.where(den > 0.0, den, 1.0)  # in [0, 1]
    big = t > TAN_PI8
    u = np.where(big, (t - 1.0) / (t + 1.0), t)  # |u| <= tan(pi/8)
    v = u / (1.0 + np.sqrt(1.0 + u * u))  # atan u = 2 atan v, |v| <= tan(pi/16)
    a = 2.0 * _atan_series(v)
    a = np.where(big, PIO4 + a, a)
    a = np.where(swap, PIO2 - a, a)
    a = np.where(x < 0.0, PI - a, a)
    return np.where(y < 0.0, -a, a)


def arccos(c) -> np.ndarray:
    """``acos c`` for ``c`` in ``[-1, 1]`` (``nan`` outside), via :func:`arctan2`."""
    c = np.asarray(c, dtype=float)
    s2 = (1.0 - c) * (1.0 + c)
    return np.where(np.abs(c) <= 1.0, arctan2(np.sqrt(np.maximum(s2, 0.0)), c), np.nan)


def exp(x) -> np.ndarray:
    """``e**x``, the same bits on every CPU (about one ulp; 0 below ~-745, inf above ~709)."""
    x = np.asarray(x, dtype=float)
    xc = np.minimum(np.maximum(np.where(np.isnan(x), 0.0, x), -746.0), 710.0)
    k = np.floor(xc * INV_LN2 + 0.5)
    r = (xc - k * LN2_HI) - k * LN2_LO
    p = E0 + r * (E1 + r * (E2 + r * (E3 + r * (E4 + r * (E5 + r * (E6 + r * (E7 + r * (
        E8 + r * (E9 + r * (E10 + r * E11))))))))))  # fmt: skip
    er = 1.0 + (r + (r * r) * p)
    # two steps of ldexp keep 2^k representable when k reaches the subnormal range
    half = np.floor(k * 0.5)
    with np.errstate(over="ignore"):  # e**710 is inf, as it should be
        out = np.ldexp(np.ldexp(er, half.astype(np.int64)), (k - half).astype(np.int64))
    return np.where(np.isnan(x), np.nan, out)


def log(x) -> np.ndarray:
    """Natural logarithm, the same bits on every CPU (``-inf`` at 0, ``nan`` below)."""
    x = np.asarray(x, dtype=float)
    pos = (x > 0.0) & np.isfinite(x)
    m, e = np.frexp(np.where(pos, x, 1.0))  # x = m 2^e, m in [0.5, 1)
    low = m < SQRT_HALF
    m = np.where(low, m * 2.0, m)  # m in [sqrt(1/2), sqrt(2))
    e = (e - low).astype(float)
    f = (m - 1.0) / (m + 1.0)
    g = f * f
    p = L0 + g * (L1 + g * (L2 + g * (L3 + g * (L4 + g * (L5 + g * (L6 + g * (L7 + g * (
        L8 + g * L9))))))))  # fmt: skip
    lm = 2.0 * f + (2.0 * f * g) * p
    out = (e * LN2_HI + lm) + e * LN2_LO
    out = np.where(x == 0.0, -np.inf, out)
    out = np.where(x == np.inf, np.inf, out)
    return np.where(pos | (x == 0.0) | (x == np.inf), out, np.nan)


def power(x, y) -> np.ndarray:
    """``x**y`` for ``x >= 0`` as ``exp(y log x)`` (``0**y`` is 0 for ``y > 0``, 1 for ``y == 0``).

    Relative error about ``|y log x|`` ulps, deterministic like the rest of the module.
    """
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    out = exp(y * log(np.where(x > 0.0, x, 1.0)))
    zero = np.where(y > 0.0, 0.0, np.where(y == 0.0, 1.0, np.inf))
    return np.where(x > 0.0, out, np.where(x == 0.0, zero, np.nan))


def hypot(x, y) -> np.ndarray:
    """``sqrt(x*x + y*y)``: exact operations only (no overflow guard; lengths are mm)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return np.sqrt(x * x + y * y)


def norm(v, axis: int = -1) -> np.ndarray:
    """Euclidean norm of 2-vectors along ``axis`` without BLAS (whose kernels vary by CPU)."""
    v = np.asarray(v, dtype=float)
    if v.shape[axis] != 2:
        return np.sqrt(np.sum(v * v, axis=axis))
    a, b = np.take(v, 0, axis=axis), np.take(v, 1, axis=axis)
    return np.sqrt(a * a + b * b)
