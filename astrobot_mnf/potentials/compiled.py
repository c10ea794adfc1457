"""Compiled (numba) MNF gradient over the measured pairs only: the per-step hot path.

:func:`mnf_gradient` returns exactly what ``MNF.gradient(q, scene.to_distances(m))``
returns (the golden tests compare whole planned fields bit for bit), without building
the full ``(P,)`` pair arrays in which unmeasured pairs read as infinitely far: such a
pair adds an exact zero to every repulsion sum, so summing the measured pairs alone,
in the same order, gives the same floating-point sums. The order mirrors
``potentials.sums.per_agent_sums`` (three ``bincount`` accumulations, robot i sides,
robot j sides, then obstacles: fiducials before the boundary, added in that order)
and the arithmetic mirrors ``confined.psi_gradient`` and ``kernel.omega_gradient``
operation by operation.

The numpy path stays the reference (``ASTROBOT_MNF_KERNEL=numpy`` selects it).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def mnf_gradient(mnf, q: np.ndarray, measured, scale: float) -> np.ndarray:
    """Gradient of every robot's MNF from a :class:`~astrobot_mnf.collision.pairs.Measurement`.

    Parameters
    ----------
    mnf : MNF
        A prepared MNF (``mnf.prepare(scene, q0)`` done).
    q : ndarray, shape (N, 2)
        Joint angles (rad).
    measured : Measurement
        Clearances (mm) and gradients of the live pairs at ``q``.
    scale : float
        The scene's ``length_scale`` (mm): the potentials see clearance / scale.

    Returns
    -------
    ndarray, shape (N, 2)
    """
    model = mnf.scene.model
    p, c, prm = measured.pairs, measured.values, mnf.params
    e = np.asarray(q, dtype=float) - mnf.targets
    en2 = np.einsum("ij,ij->i", e, e)
    peer = mnf.association.peer_sum(en2)
    rr = model.rr_pairs[p.rr]
    bd = c.bd is not None
    # powers stay in numpy: its pow differs from libm's in the last bit for some
    # arguments, and the compiled path must reproduce the reference exactly
    v_rr, s_rr = _terms(c.rr, scale, prm.d_floor)
    v_rf, s_rf = _terms(c.rf, scale, prm.d_floor)
    v_bd, s_bd = _terms(c.bd if bd else np.zeros(0), scale, prm.d_floor)
    en = np.sqrt(en2)
    ia = 1.0 / np.asarray(mnf.alpha, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        radial = np.where(en > 0, ia * en ** (ia - 2.0), 0.0)
    return _gradient(
        e,
        en,
        peer,
        ia,
        radial,
        en**ia,
        mnf.radius,
        rr[:, 0].copy(),
        rr[:, 1].copy(),
        v_rr,
        s_rr,
        c.rr_grad_i,
        c.rr_grad_j,
        model.rf_pairs[p.rf, 0],
        v_rf,
        s_rf,
        c.rf_grad,
        p.bd if bd else np.zeros(0, np.intp),
        v_bd,
        s_bd,
        c.bd_grad if bd else np.zeros((0, 2)),
        float(scale),
        prm.lambda1,
        prm.lambda2,
        prm.lambda3,
        prm.beta,
    )


def _terms(c: np.ndarray, scale: float, d_floor: float):
    """Value 1/d^2 and slope -2/d^3 of each measured clearance, as the reference has them."""
    d = np.maximum(c / scale, d_floor)
    return d**-2, -2.0 * d**-3


@njit(cache=True, error_model="numpy")
def _accumulate(idx, value, slope, g, scale, total, grad):
    # one bincount pass over the measured pairs, in their order
    for k in range(idx.size):
        a = idx[k]
        total[a] += value[k]
        grad[a, 0] += slope[k] * (g[k, 0] / scale)
        grad[a, 1] += slope[k] * (g[k, 1] / scale)


@njit(cache=True, error_model="numpy")
def _gradient(
    e, en, peer, ia, radial, eia, radius, ri, rj, v_rr, s_rr, g_i, g_j,
    rf_a, v_rf, s_rf, g_rf, bd_a, v_bd, s_bd, g_bd, scale, l1, l2, l3, beta,
):  # fmt: skip
    n = e.shape[0]
    t_i, t_j, t_o = np.zeros(n), np.zeros(n), np.zeros(n)
    gr_i, gr_j, gr_o = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    _accumulate(ri, v_rr, s_rr, g_i, scale, t_i, gr_i)
    _accumulate(rj, v_rr, s_rr, g_j, scale, t_j, gr_j)
    _accumulate(rf_a, v_rf, s_rf, g_rf, scale, t_o, gr_o)
    _accumulate(bd_a, v_bd, s_bd, g_bd, scale, t_o, gr_o)
    out = np.empty((n, 2))
    for a in range(n):
        if en[a] < radius[a]:  # inside the confinement region: the kernel beta*|e|
            norm = np.sqrt(e[a, 0] * e[a, 0] + e[a, 1] * e[a, 1])
            for k in range(2):
                out[a, k] = beta * e[a, k] / norm if norm > 0 else 0.0
            continue
        rsum = t_i[a] + t_j[a] + t_o[a]
        rep = l2 * ia[a]
        for k in range(2):
            rg = gr_i[a, k] + gr_j[a, k] + gr_o[a, k]
            g = 2.0 * (l1 + l3 * peer[a]) * e[a, k]
            out[a, k] = g + rep * (radial[a] * rsum * e[a, k] + eia[a] * rg)
    return out
