"""Fibers on the beta arm and the one inverse kinematics that places them.

A fiber is an offset ``(u, v)`` (mm) in the beta-arm frame: ``u`` along the arm
from the elbow, ``v`` to its left. Without named fibers in the layout every robot
has one fiber, the default, at ``(beta_len, 0)`` — the tip that
:func:`astrobot_mnf.kinematics.fiber` uses; a layout may name fibers per robot
(``Robot.fibers``, the same frame as :func:`astrobot_mnf.kinematics.fiber_xy`).
:func:`solve_ik` is the single place where an offset enters the inverse kinematics
of the assignment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from astrobot_mnf import numerics as nm

DEFAULT_FIBER = ""


@dataclass(frozen=True)
class FiberSet:
    """The fibers every robot carries.

    Attributes
    ----------
    names : tuple of str
        Fiber names; ``("",)`` when the layout names none (the default tip).
    offsets : ndarray, shape (F, N, 2)
        ``(u, v)`` offset (mm) of fiber ``f`` on robot ``n`` in its beta-arm frame;
        ``nan`` where robot ``n`` does not carry fiber ``f``.
    """

    names: tuple[str, ...]
    offsets: np.ndarray


def layout_fibers(layout) -> FiberSet:
    """The fibers of ``layout``: its named fibers, or the default beta-arm tip.

    Named fibers come from ``Robot.fibers`` (``layout.fiber_names`` and
    ``layout.fiber_offsets``); rows of robots that do not carry a fiber are
    ``nan``. Robots that carry no named fiber keep the default tip, listed as
    fiber ``""``.
    """
    arr = layout.arrays
    n = len(arr.ids)
    tip = np.stack([arr.beta_len, np.zeros(n)], axis=1)
    names = tuple(getattr(layout, "fiber_names", ()))
    if not names:
        return FiberSet((DEFAULT_FIBER,), tip[None])
    offs = np.stack([np.asarray(layout.fiber_offsets(name), dtype=float) for name in names])
    bare = np.isnan(offs[..., 0]).all(axis=0)  # robots without any named fiber
    if bare.any():
        names = (DEFAULT_FIBER, *names)
        offs = np.concatenate([np.where(bare[:, None], tip, np.nan)[None], offs])
    return FiberSet(names, offs)


def solve_ik(arr, robots: np.ndarray, xy: np.ndarray, offset: np.ndarray, tol: float = 1e-9):
    """Joint angles that put a fiber at ``offset`` of robots ``robots`` on ``xy``.

    Parameters
    ----------
    arr : RobotArrays
        ``layout.arrays``.
    robots : ndarray of int, shape (M,)
        Robot index of each row.
    xy : ndarray, shape (M, 2)
        Fiber targets (mm, focal-plane frame).
    offset : ndarray, shape (M, 2)
        Fiber offset ``(u, v)`` in the beta-arm frame of each row (mm).
    tol : float
        Tolerance (mm) at the edges of the annulus.

    Returns
    -------
    angles : ndarray, shape (M, 2, 2)
        ``angles[m, k]`` is ``(alpha, beta)`` (rad) of elbow branch ``k`` (0: the
        ``beta' >= 0`` branch of the effective arm, 1: the other one).
    ok : ndarray of bool, shape (M, 2)
        The branch reaches ``xy`` within the joint limits.
    """
    a = arr.alpha_len[robots]
    b = nm.hypot(offset[:, 0], offset[:, 1])  # effective beta arm: elbow to fiber
    delta = nm.arctan2(offset[:, 1], offset[:, 0])  # fiber direction off the arm axis
    d = xy - arr.base[robots]
    r2 = np.einsum("ij,ij->i", d, d)
    r = np.sqrt(r2)
    reach = (r <= a + b + tol) & (r >= np.abs(a - b) - tol)
    cosb = np.clip((r2 - a * a - b * b) / (2 * a * b), -1.0, 1.0)
    bp = nm.arccos(cosb)
    phi = nm.arctan2(d[:, 1], d[:, 0]) - arr.orientation[robots]
    alo, ahi = arr.alpha_limits[robots, 0], arr.alpha_limits[robots, 1]
    blo, bhi = arr.beta_limits[robots, 0], arr.beta_limits[robots, 1]
    angles = np.empty((len(robots), 2, 2))
    ok = np.empty((len(robots), 2), dtype=bool)
    for k, sign in enumerate((1.0, -1.0)):
        beff = sign * bp
        sb, cb = nm.sincos(beff)
        alpha = phi - nm.arctan2(b * sb, a + b * cb)
        alpha = _wrap(alpha, alo, ahi)
        beta = _wrap(beff - delta, blo, bhi)
        angles[:, k, 0], angles[:, k, 1] = alpha, beta
        ok[:, k] = reach & (alpha <= ahi + 1e-9) & (beta <= bhi + 1e-9)
    return angles, ok


def _wrap(q: np.ndarray, lo: np.ndarray, hi: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """``q`` shifted by a multiple of 2*pi into ``[lo, lo + 2*pi)``; kept as is when
    already within ``[lo - tol, hi + tol]`` (so a limit value is not wrapped away)."""
    inside = (q >= lo - tol) & (q <= hi + tol)
    return np.where(inside, q, lo + np.mod(q - lo, 2 * np.pi))
