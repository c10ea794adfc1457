"""The scene interface the potentials and the coordinator see.

A scene holds N agents with a 2-D configuration each (a position for point
agents, joint angles ``(alpha, beta)`` for astrobots), their targets, box bounds,
the pairs of agents and the (agent, obstacle) pairs considered for repulsion, and
answers the one question the potentials need: the clearance ("distance") of each
pair and its gradient with respect to each agent's *own* configuration.

Everything is vectorized over pairs so that the per-step path of the coordinator
has no per-agent Python loop.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SceneDistances:
    """Clearances of every considered pair at one configuration.

    Attributes
    ----------
    pair : ndarray, shape (P,)
        Clearance of each agent pair ``scene.pairs[p] = (i, j)``; <= 0 means contact.
    pair_grad_i, pair_grad_j : ndarray, shape (P, 2)
        Gradient of ``pair[p]`` with respect to agent i's (resp. j's) own configuration.
    obstacle : ndarray, shape (M,)
        Clearance of each (agent, obstacle) pair ``scene.obstacle_pairs[m]``.
    obstacle_grad : ndarray, shape (M, 2)
        Gradient of ``obstacle[m]`` with respect to the agent's configuration.
    """

    pair: np.ndarray
    pair_grad_i: np.ndarray
    pair_grad_j: np.ndarray
    obstacle: np.ndarray
    obstacle_grad: np.ndarray


class Scene(ABC):
    """Abstract scene: agents, targets, bounds, neighbour pairs and clearances.

    Subclasses set ``targets``, ``lower``, ``upper`` (all (N, 2)), ``pairs`` (P, 2)
    with i < j and ``obstacle_pairs`` (M, 2) as (agent, obstacle) indices, and
    implement :meth:`distances` and :meth:`confinement_radius`.
    """

    targets: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    pairs: np.ndarray
    obstacle_pairs: np.ndarray

    @property
    def n_agents(self) -> int:
        """Number of agents N."""
        return int(self.targets.shape[0])

    @abstractmethod
    def distances(self, q: np.ndarray) -> SceneDistances:
        """Clearances and their gradients at configuration ``q`` of shape (N, 2)."""

    @abstractmethod
    def confinement_radius(self) -> np.ndarray:
        """Largest object-free radius around each target, shape (N,).

        Measured in the scene's configuration space with the other agents at
        their targets (the configuration the agents converge to).
        """

    def collisions(self, q: np.ndarray) -> int:
        """Number of agent pairs and (agent, obstacle) pairs in contact (clearance <= 0)."""
        d = self.distances(q)
        return int(np.count_nonzero(d.pair <= 0.0) + np.count_nonzero(d.obstacle <= 0.0))

    def nearest_clearance(self, dist: SceneDistances) -> np.ndarray:
        """Each agent's smallest clearance to any object it is paired with, shape (N,).

        ``inf`` for an agent with no pairs. Used to bound a discrete step: an agent
        that moves less than a fraction of it cannot reach contact in one step.
        """
        near = np.full(self.n_agents, np.inf)
        if len(self.pairs):
            np.minimum.at(near, self.pairs[:, 0], dist.pair)
            np.minimum.at(near, self.pairs[:, 1], dist.pair)
        if len(self.obstacle_pairs):
            np.minimum.at(near, self.obstacle_pairs[:, 0], dist.obstacle)
        return near

    def probe(self, i: int, qi: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clearances of agent ``i`` to every object it is paired with, at K trial configurations.

        Used by the confinement-factor solver, which needs agent i's potential as a
        function of its own configuration with everything else frozen.

        Parameters
        ----------
        i : int
            Agent index.
        qi : ndarray, shape (K, 2)
            Trial configurations of agent i.
        q : ndarray, shape (N, 2)
            Configuration of all agents (row i is ignored).

        Returns
        -------
        dist : ndarray, shape (K, n_i)
            Clearance to each object involving i: its agent pairs first (in
            ``pairs`` order), then its obstacle pairs.
        grad : ndarray, shape (K, n_i, 2)
            Gradient of each clearance w.r.t. agent i's configuration.

        Notes
        -----
        This generic version calls :meth:`distances` once per trial configuration;
        scenes with a cheap closed form should override it.
        """
        pi = np.flatnonzero((self.pairs[:, 0] == i) | (self.pairs[:, 1] == i))
        oi = np.flatnonzero(self.obstacle_pairs[:, 0] == i)
        first = self.pairs[pi, 0] == i
        qi = np.atleast_2d(np.asarray(qi, dtype=float))
        dist = np.empty((qi.shape[0], pi.size + oi.size))
        grad = np.empty((qi.shape[0], pi.size + oi.size, 2))
        qq = np.array(q, dtype=float, copy=True)
        for k, row in enumerate(qi):
            qq[i] = row
            d = self.distances(qq)
            dist[k, : pi.size] = d.pair[pi]
            dist[k, pi.size :] = d.obstacle[oi]
            grad[k, : pi.size] = np.where(first[:, None], d.pair_grad_i[pi], d.pair_grad_j[pi])
            grad[k, pi.size :] = d.obstacle_grad[oi]
        return dist, grad
