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

from astrobot_mnf.kernels import jit
from astrobot_mnf.numerics_compiled import power_into
from astrobot_mnf.potentials.confined import inverse_square, radial_terms


class CompiledMNFGradient:
    """``gradient(q, measurement)`` of a prepared MNF, compiled (see the module docstring).

    Parameters
    ----------
    mnf : MNF
        A prepared MNF (``mnf.prepare(scene, q0)`` done).
    scale : float
        The scene's ``length_scale`` (mm): the potentials see clearance / scale.

    Notes
    -----
    The kernel reads each measured pair's robots from the model's pair tables, so
    nothing is re-indexed when the set of moving robots changes.
    """

    def __init__(self, mnf, scale: float):
        self.mnf, self.scale = mnf, float(scale)
        self.model = mnf.scene.model
        n = self.model.n_robots
        self.ia = np.array(np.broadcast_to(1.0 / np.asarray(mnf.alpha, float), (n,)))  # writeable
        self.rr_pairs = np.ascontiguousarray(self.model.rr_pairs, dtype=np.intp)
        self.rf_pairs = np.ascontiguousarray(self.model.rf_pairs, dtype=np.intp)
        self.bd_rows = np.arange(self.model.n_robots, dtype=np.intp)[:, None]

    def __call__(self, q: np.ndarray, measured) -> np.ndarray:
        """Gradient (N, 2) of every robot's MNF at ``q`` from the clearances ``measured``."""
        mnf, prm, scale = self.mnf, self.mnf.params, self.scale
        p, c = measured.pairs, measured.values
        e = np.asarray(q, dtype=float) - mnf.targets
        en2 = e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1]  # what einsum("ij,ij->i") computes
        peer = mnf.association.peer_sum(en2)
        bd = c.boundary is not None
        v_rr, s_rr = _terms(c.rr, scale, prm.d_floor)
        v_rf, s_rf = _terms(c.rf, scale, prm.d_floor)
        v_bd, s_bd = _terms(c.boundary if bd else _EMPTY, scale, prm.d_floor)
        en = np.sqrt(en2)
        ia = self.ia
        eia = np.empty_like(en)
        power_into(en, ia, eia)  # numerics.power, compiled: the same bits
        radial = radial_terms(en, ia, eia)
        return _gradient(
            e, en, peer, ia, radial, eia, mnf.radius,
            self.rr_pairs, p.rr, v_rr, s_rr, c.rr_grad_i, c.rr_grad_j,
            self.rf_pairs, p.rf, v_rf, s_rf, c.rf_grad,
            self.bd_rows, p.bd if bd else _NO_ROWS, v_bd, s_bd, c.boundary_grad if bd else _NO_GRAD,
            scale, prm.lambda1, prm.lambda2, prm.lambda3, prm.beta,
        )  # fmt: skip


_EMPTY = np.zeros(0)
_NO_ROWS = np.zeros(0, np.intp)
_NO_GRAD = np.zeros((0, 2))


def _terms(c: np.ndarray, scale: float, d_floor: float):
    """Value 1/d^2 and slope -2/d^3 of each measured clearance, as the reference has them."""
    return inverse_square(np.maximum(c / scale, d_floor))


@jit
def _accumulate(table, rows, col, value, slope, g, scale, total, grad):
    # one bincount pass over the measured pairs, in their order; robot = table[row, col]
    for k in range(rows.size):
        a = table[rows[k], col]
        total[a] += value[k]
        grad[a, 0] += slope[k] * (g[k, 0] / scale)
        grad[a, 1] += slope[k] * (g[k, 1] / scale)


@jit
def _gradient(
    e, en, peer, ia, radial, eia, radius, rr_pairs, rr, v_rr, s_rr, g_i, g_j,
    rf_pairs, rf, v_rf, s_rf, g_rf, bd_rows, bd, v_bd, s_bd, g_bd, scale, l1, l2, l3, beta,
):  # fmt: skip
    n = e.shape[0]
    t_i, t_j, t_o = np.zeros(n), np.zeros(n), np.zeros(n)
    gr_i, gr_j, gr_o = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    _accumulate(rr_pairs, rr, 0, v_rr, s_rr, g_i, scale, t_i, gr_i)
    _accumulate(rr_pairs, rr, 1, v_rr, s_rr, g_j, scale, t_j, gr_j)
    _accumulate(rf_pairs, rf, 0, v_rf, s_rf, g_rf, scale, t_o, gr_o)
    _accumulate(bd_rows, bd, 0, v_bd, s_bd, g_bd, scale, t_o, gr_o)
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
