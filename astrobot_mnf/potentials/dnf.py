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

from astrobot_mnf import numerics as nm
from astrobot_mnf.potentials.confined import wall_clearances
from astrobot_mnf.potentials.params import DecentralizedNFParams, DNFParams
from astrobot_mnf.potentials.sums import per_agent_sums
from astrobot_mnf.scenes.base import Scene, SceneDistances


def sigma(d: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Sensing bump and its derivative d(sigma)/dd."""
    x = np.clip(d / radius, 0.0, 1.0)
    s = x * x * (2.0 - x * x)
    ds = np.where(d < radius, (4.0 * x - 4.0 * (x * x * x)) / radius, 0.0)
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
            n, pairs, opairs, dist, nm.log(sp), nm.log(so), dsp / sp, dso / so
        )
        return e, gamma, nm.exp(logg), dlog

    def value(self, q: np.ndarray, dist: SceneDistances) -> np.ndarray:
        """phi_i for every agent, shape (N,), in [0, 1]."""
        _, gamma, g, _ = self._parts(q, dist)
        k = self.params.k
        return gamma / nm.power(nm.power(gamma, k) + g, 1.0 / k)

    def gradient(self, q: np.ndarray, dist: SceneDistances) -> np.ndarray:
        """Gradient of phi_i w.r.t. q_i, shape (N, 2)."""
        e, gamma, g, dlog = self._parts(q, dist)
        k = self.params.k
        factor = g * nm.power(nm.power(gamma, k) + g, -1.0 / k - 1.0)
        grad_gamma = 2.0 * e / self.scale
        return factor[:, None] * (grad_gamma - (gamma / k)[:, None] * dlog)


def cooperation(g: np.ndarray, height: float, width: float) -> tuple[np.ndarray, np.ndarray]:
    """The cooperation term f(G) of Dimarogonas et al. and its derivative.

    ``f(G) = Y (1 - 3 (G/X)^2 + 2 (G/X)^3)`` for ``G <= X``, 0 beyond: C^1, f(0) = Y,
    f(X) = f'(X) = 0. It is what keeps an agent that sits at its target (gamma = 0)
    responsive: without it phi_i = 0 / G^(1/k) would ignore a neighbour closing in.
    """
    x = np.clip(g / width, 0.0, 1.0)
    f = height * (1.0 - 3.0 * x**2 + 2.0 * (x * x * x))
    df = height * (-6.0 * x + 6.0 * x**2) / width
    return f, df


class DecentralizedNF:
    """The decentralized navigation function of De Gennaro and Jadbabaie (ACC 2006).

    The seed paper's DNF reference. Each agent i descends

        phi_i = (gamma_i + f_i) / ((gamma_i + f_i)^k + G_i)^(1/k),
        gamma_i = |e_i|^2 / L^2,  G_i = prod_j sigma(d_ij) * prod_walls sigma(d_iw),

    with the local-sensing bump :func:`sigma` (only objects and walls closer than
    the sensing radius count) and the cooperation term f_i = f(G_i) of
    :func:`cooperation`. The walls of the configuration box are obstacles (the
    reference uses a circular workspace whose boundary term is R^2 - |q|^2; ours is
    the four walls of the rectangle, each with the same bump).

    Gradient (own configuration), with dlog = sum sigma'/sigma grad d = grad G / G:

        grad phi_i = G (u^k + G)^(-1/k-1) [grad gamma + (f'(G) G - u/k) dlog],  u = gamma + f.

    Parameters
    ----------
    params : DecentralizedNFParams
    """

    name = "DNF"

    def __init__(self, params: DecentralizedNFParams | None = None):
        self.params = params or DecentralizedNFParams()

    def prepare(self, scene: Scene, q0: np.ndarray | None = None) -> None:
        """Bind to ``scene`` and fix the length scale L and the wall positions."""
        self.scene = scene
        self.targets = np.asarray(scene.targets, dtype=float)
        self.lower = np.asarray(scene.lower, dtype=float)
        self.upper = np.asarray(scene.upper, dtype=float)
        self.inset = float(getattr(scene, "agent_radius", 0.0))
        self.scale = float(self.params.scale or np.max(self.upper - self.lower))

    def _parts(self, q: np.ndarray, dist: SceneDistances):
        n = len(self.targets)
        p = self.params
        q = np.asarray(q, dtype=float)
        e = (q - self.targets) / self.scale
        gamma = np.einsum("ij,ij->i", e, e)
        sp, dsp = sigma(np.maximum(dist.pair, p.d_floor), p.sensing_radius)
        so, dso = sigma(np.maximum(dist.obstacle, p.d_floor), p.sensing_radius)
        logg, dlog = per_agent_sums(
            n, self.scene.pairs, self.scene.obstacle_pairs, dist,
            nm.log(sp), nm.log(so), dsp / sp, dso / so,
        )  # fmt: skip
        if p.walls:
            # Clearance to the low and high wall in each dimension, (N, 2) each.
            low, high = wall_clearances(q, self.lower, self.upper, self.inset)
            low, high = np.maximum(low, p.d_floor), np.maximum(high, p.d_floor)
            sl, dsl = sigma(low, p.sensing_radius)
            sh, dsh = sigma(high, p.sensing_radius)
            logg = logg + np.sum(nm.log(sl) + nm.log(sh), axis=1)
            dlog = dlog + dsl / sl - dsh / sh
        g = nm.exp(logg)
        f, df = cooperation(g, p.f_height, p.f_width)
        return e, gamma + f, g, df, dlog

    def value(self, q: np.ndarray, dist: SceneDistances) -> np.ndarray:
        """phi_i for every agent, shape (N,), in [0, 1]."""
        _, u, g, _, _ = self._parts(q, dist)
        k = self.params.k
        return u / nm.power(nm.power(u, k) + g, 1.0 / k)

    def gradient(self, q: np.ndarray, dist: SceneDistances) -> np.ndarray:
        """Gradient of phi_i w.r.t. q_i, shape (N, 2)."""
        e, u, g, df, dlog = self._parts(q, dist)
        k = self.params.k
        factor = g * nm.power(nm.power(u, k) + g, -1.0 / k - 1.0)
        inner = 2.0 * e / self.scale + (df * g - u / k)[:, None] * dlog
        return factor[:, None] * inner
