"""The meta navigation function: psi outside the confinement region, omega inside."""

from __future__ import annotations

import numpy as np

from astrobot_mnf.errors import InputError
from astrobot_mnf.potentials.associations import Association
from astrobot_mnf.potentials.confined import (
    psi_gradient,
    psi_value,
    repulsion_sums,
    wall_repulsion,
)
from astrobot_mnf.potentials.confinement import (
    AlphaDagger,
    CriticalPointFinder,
    agent_field,
    solve_alpha_dagger,
)
from astrobot_mnf.potentials.kernel import omega_gradient, omega_value
from astrobot_mnf.potentials.params import MNFParams
from astrobot_mnf.scenes.base import Scene, SceneDistances


class MNF:
    """Meta navigation function of every agent of a scene.

    Parameters
    ----------
    params : MNFParams
        Factors; ``params.alpha=None`` solves alpha-dagger per agent in :meth:`prepare`.
    association : Association, optional
        Coalitions; default total association.
    grid : int
        Grid resolution of the critical-point search (per dimension).
    walls : bool
        Whether the walls of the configuration box are obstacles of psi (one 1/d^2
        term per wall, :func:`~astrobot_mnf.potentials.confined.wall_repulsion`), as
        the paper assumes for MNFs and DNFs alike; the alpha-dagger search sees them
        too. Off by default (the astrobot scenes' boxes are joint limits, not walls).

    Attributes
    ----------
    alpha : ndarray, shape (N,)
        Confinement factor of each agent (after :meth:`prepare`).
    radius : ndarray, shape (N,)
        Confinement radius r of each agent.
    solves : list of AlphaDagger
        Per-agent solver outcomes (empty when alpha was given).
    """

    name = "MNF"

    def __init__(
        self,
        params: MNFParams,
        association: Association | None = None,
        grid: int = 41,
        walls: bool = False,
    ):
        self.params = params
        self.walls = bool(walls)
        self.association = association
        self.grid = grid
        self.alpha = None
        self.radius = None
        self.solves: list[AlphaDagger] = []

    def prepare(self, scene: Scene, q0: np.ndarray) -> None:
        """Compute r and alpha (solving alpha-dagger if needed) for ``scene`` started at ``q0``."""
        n = scene.n_agents
        key = (id(scene), np.asarray(q0, dtype=float).tobytes())
        if getattr(self, "_prepared_for", None) == key:
            return  # already solved for this scene and start (the solve is the costly part)
        self._prepared_for = key
        self.scene = scene
        self.targets = np.asarray(scene.targets, dtype=float)
        if self.association is None:
            self.association = Association.total(n)
        if self.association.labels.shape != (n,):
            raise InputError(
                f"association: {self.association.labels.shape[0]} labels for {n} agents"
            )
        r = np.asarray(scene.confinement_radius(), dtype=float)
        if np.any(r <= 0):
            bad = int(np.flatnonzero(r <= 0)[0])
            raise InputError(
                f"targets: agent {bad}'s target touches an object (confinement radius {r[bad]:.3g})"
            )
        self.radius = r
        self.lower = np.asarray(scene.lower, dtype=float)
        self.upper = np.asarray(scene.upper, dtype=float)
        self.inset = float(getattr(scene, "agent_radius", 0.0))
        if self.params.alpha is not None:
            self.alpha = np.full(n, float(self.params.alpha))
            self.solves = []
            return
        q0 = np.asarray(q0, dtype=float)
        e0 = q0 - self.targets
        peer = self.association.peer_sum(np.einsum("ij,ij->i", e0, e0))
        self.solves = []
        for i in range(n):  # once per run, not in the per-step path
            finder = CriticalPointFinder(
                agent_field(scene, i, q0, peer[i], self.params, walls=self.walls),
                grid=self.grid,
            )
            self.solves.append(solve_alpha_dagger(finder, float(r[i])))
        self.alpha = np.array([s.alpha for s in self.solves])

    def _parts(self, q: np.ndarray, dist: SceneDistances):
        e = np.asarray(q, dtype=float) - self.targets
        en2 = np.einsum("ij,ij->i", e, e)
        rsum, rgrad = repulsion_sums(
            len(e), self.scene.pairs, self.scene.obstacle_pairs, dist, self.params.d_floor
        )
        if self.walls:
            wsum, wgrad = wall_repulsion(q, self.lower, self.upper, self.inset, self.params.d_floor)
            rsum, rgrad = rsum + wsum, rgrad + wgrad
        peer = self.association.peer_sum(en2)
        inside = np.sqrt(en2) < self.radius
        return e, rsum, rgrad, peer, inside

    def value(self, q: np.ndarray, dist: SceneDistances) -> np.ndarray:
        """phi_i for every agent, shape (N,)."""
        e, rsum, _, peer, inside = self._parts(q, dist)
        psi = psi_value(e, rsum, peer, self.alpha, self.params)
        return np.where(inside, omega_value(e, self.params.beta), psi)

    def gradient(self, q: np.ndarray, dist: SceneDistances) -> np.ndarray:
        """Gradient of phi_i w.r.t. q_i for every agent, shape (N, 2)."""
        e, rsum, rgrad, peer, inside = self._parts(q, dist)
        g_psi = psi_gradient(e, rsum, rgrad, peer, self.alpha, self.params)
        return np.where(inside[:, None], omega_gradient(e, self.params.beta), g_psi)
