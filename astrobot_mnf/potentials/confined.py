"""The confined function psi of the seed paper (eq. psi) and its analytic gradient.

For agent i with e_i = q_i - q_i^t, clearances d_ij to every other object j
(agents and obstacles) and coalition peer sum S_i = sum_k |e_k|^2:

    psi_i = l1 |e_i|^2 + (l2/a) |e_i|^(1/a) sum_j 1/d_ij^2 + l3 |e_i|^2 S_i

The gradient is each agent's own: w.r.t. q_i with the peers' errors in S_i held
fixed (each agent descends its own potential; peers only shape it).
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.potentials.params import MNFParams
from astrobot_mnf.potentials.sums import per_agent_sums
from astrobot_mnf.scenes.base import SceneDistances


def repulsion_sums(
    n: int, pairs: np.ndarray, obstacle_pairs: np.ndarray, dist: SceneDistances, d_floor: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per-agent sum of 1/d^2 over its objects and the gradient of that sum.

    Parameters
    ----------
    n : int
        Number of agents.
    pairs, obstacle_pairs : ndarray
        The scene's pair index arrays.
    dist : SceneDistances
        Clearances at the current configuration.
    d_floor : float
        Clearances below it count as ``d_floor``; the gradient there keeps the
        value it has at ``d_floor`` so a touching agent is still pushed apart.

    Returns
    -------
    rsum : ndarray, shape (N,)
    rgrad : ndarray, shape (N, 2)
        Gradient of ``rsum[i]`` w.r.t. q_i.
    """
    vp, sp = inverse_square(np.maximum(dist.pair, d_floor))
    vo, so = inverse_square(np.maximum(dist.obstacle, d_floor))
    return per_agent_sums(n, pairs, obstacle_pairs, dist, vp, vo, sp, so)


def wall_clearances(q: np.ndarray, lower, upper, inset: float) -> tuple[np.ndarray, np.ndarray]:
    """Clearance of each point to the low and the high wall of its box, per dimension.

    ``q`` (..., 2) against ``lower`` / ``upper`` (broadcast); ``inset`` is the agent's
    radius (a disc touches a wall when its centre is ``inset`` away). Returns
    ``(low, high)``, each of ``q``'s shape; their gradients w.r.t. q are +1 and -1.
    The one wall geometry of the DNF's sensing bumps and of the MNF's wall term.
    """
    q = np.asarray(q, dtype=float)
    return q - lower - inset, upper - q - inset


def wall_repulsion(
    q: np.ndarray, lower, upper, inset: float, d_floor: float
) -> tuple[np.ndarray, np.ndarray]:
    """Sum of 1/d^2 over the four walls of the box and its gradient w.r.t. q.

    The paper's boundary as an obstacle of the confined function (its "uniform
    boundary maximality", as for DNFs): each wall adds one 1/d^2 term to the
    repulsion sum, d floored at ``d_floor`` as for objects. Shapes: ``q`` (..., 2);
    returns the sum (...,) and the gradient (..., 2).
    """
    low, high = wall_clearances(q, lower, upper, inset)
    vl, sl = inverse_square(np.maximum(low, d_floor))
    vh, sh = inverse_square(np.maximum(high, d_floor))
    return np.sum(vl + vh, axis=-1), sl - sh


def inverse_square(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(1/d^2, -2/d^3)``: the repulsion term of one clearance and its slope.

    Written with divisions, not ``d**-2``: numpy's ``power`` depends on the CPU
    (:mod:`astrobot_mnf.numerics`).
    """
    inv2 = 1.0 / (d * d)
    return inv2, -2.0 * inv2 / d


def radial_terms(en: np.ndarray, ia, eia: np.ndarray) -> np.ndarray:
    """``ia |e|^(ia - 2)`` from ``eia = |e|^ia``; 0 at ``e = 0`` (see :func:`psi_gradient`)."""
    safe = np.where(en > 0, en, 1.0)
    return np.where(en > 0, ia * eia / (safe * safe), 0.0)


def psi_value(
    e: np.ndarray, rsum: np.ndarray, peer: np.ndarray, alpha: np.ndarray, p: MNFParams
) -> np.ndarray:
    """Confined function from its ingredients; any leading shape ``(..., 2)``.

    Parameters
    ----------
    e : ndarray, shape (..., 2)
        Error to the target.
    rsum : ndarray, shape (...)
        Sum of 1/d^2 over the agent's objects.
    peer : ndarray, shape (...)
        Associative peer sum S_i.
    alpha : ndarray or float
        Confinement factor, broadcast against ``rsum``.
    p : MNFParams
        Factors.
    """
    en2 = np.einsum("...k,...k->...", e, e)
    en = np.sqrt(en2)
    return (
        p.lambda1 * en2
        + (p.lambda2 / alpha) * nm.power(en, 1.0 / alpha) * rsum
        + p.lambda3 * en2 * peer
    )


def psi_gradient(
    e: np.ndarray,
    rsum: np.ndarray,
    rgrad: np.ndarray,
    peer: np.ndarray,
    alpha: np.ndarray,
    p: MNFParams,
) -> np.ndarray:
    """Gradient of :func:`psi_value` w.r.t. the agent's own configuration, shape (..., 2).

    ``rgrad`` (..., 2) is the gradient of ``rsum``. At e = 0 the term
    |e|^(1/a-2) e is singular; it is set to 0 there (the MNF never uses psi
    inside the confinement region, which contains the target).
    """
    alpha = np.asarray(alpha, dtype=float)
    en = np.sqrt(np.einsum("...k,...k->...", e, e))
    ia = 1.0 / alpha
    eia = nm.power(en, ia)
    radial = radial_terms(en, ia, eia)
    rep = (p.lambda2 * ia)[..., None] if np.ndim(ia) else p.lambda2 * ia
    gradient = (2.0 * (p.lambda1 + p.lambda3 * peer))[..., None] * e
    gradient = gradient + rep * ((radial * rsum)[..., None] * e + eia[..., None] * rgrad)
    return gradient
