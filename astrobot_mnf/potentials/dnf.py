"""Decentralized navigation function (DNF) baseline.

The form of Tanner & Kumar ("Towards decentralization of multi-robot navigation
functions", ICRA 2005) as used by De Gennaro & Jadbabaie ("Decentralized
control of connectivity for multi-agent systems", CDC 2006, and the paper's
reference "Formation control ... using decentralized navigation functions",
ACC 2006):

    phi_i = gamma_i / (gamma_i^k + G_i)^(1/k),   gamma_i = |e_i|^2 / L^2,
    G_i = prod_j sigma(d_ij),

over the agent's neighbours j (agents and obstacles), with the local-sensing
bump sigma(d) = x^2 (2 - x^2), x = d / R_s for d < R_s and 1 beyond (C^1,
sigma(0) = 0), so only neighbours within the sensing radius R_s matter.

Gradient (own configuration), with G computed through logs to avoid overflow:

    grad phi_i = G (gamma^k + G)^(-1/k-1) [grad gamma - (gamma/k) sum_j sigma'/sigma grad d_ij]
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.potentials.params import DNFParams
from astrobot_mnf.potentials.sums import per_agent_sums
from astrobot_mnf.scenes.base import Scene, SceneDistances


def sigma(d: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Sensing bump and its derivative d(sigma)/dd."""
    x = np.clip(d / radius, 0.0, 1.0)
    s = x * x * (2.0 - x * x)
    ds = np.where(d < radius, (4.0 * x - 4.0 * x**3) / radius, 0.0)
    return s, ds


class DNF:
    """DNF of every agent, same protocol as :class:`~astrobot_mnf.potentials.MNF`.

    Parameters
    ----------
    params : DNFParams
    """

    name = "DNF"

    def __init__(self, params: DNFParams | None = None):
        self.params = params or DNFParams()

    def prepare(self, scene: Scene, q0: np.ndarray | None = None) -> None:
        """Bind to ``scene`` and fix the length scale L."""
        self.scene = scene
        self.targets = np.asarray(scene.targets, dtype=float)
        ext = np.max(np.asarray(scene.upper) - np.asarray(scene.lower))
        self.scale = float(self.params.scale or ext)

    def _parts(self, q: np.ndarray, dist: SceneDistances):
        n = len(self.targets)
        p = self.params
        e = (np.asarray(q, dtype=float) - self.targets) / self.scale
        gamma = np.einsum("ij,ij->i", e, e)
        pairs, opairs = self.scene.pairs, self.scene.obstacle_pairs
        sp, dsp = sigma(np.maximum(dist.pair, p.d_floor), p.sensing_radius)
        so, dso = sigma(np.maximum(dist.obstacle, p.d_floor), p.sensing_radius)
        logg, dlog = per_agent_sums(
            n, pairs, opairs, dist, np.log(sp), np.log(so), dsp / sp, dso / so
        )
        return e, gamma, np.exp(logg), dlog

    def value(self, q: np.ndarray, dist: SceneDistances) -> np.ndarray:
        """phi_i for every agent, shape (N,), in [0, 1]."""
        _, gamma, g, _ = self._parts(q, dist)
        k = self.params.k
        return gamma / (gamma**k + g) ** (1.0 / k)

    def gradient(self, q: np.ndarray, dist: SceneDistances) -> np.ndarray:
        """Gradient of phi_i w.r.t. q_i, shape (N, 2)."""
        e, gamma, g, dlog = self._parts(q, dist)
        k = self.params.k
        factor = g * (gamma**k + g) ** (-1.0 / k - 1.0)
        grad_gamma = 2.0 * e / self.scale
        return factor[:, None] * (grad_gamma - (gamma / k)[:, None] * dlog)
