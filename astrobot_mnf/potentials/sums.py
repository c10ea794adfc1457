"""Per-agent sums over an agent's pairs, the common core of the MNF and DNF terms."""

from __future__ import annotations

import numpy as np

from astrobot_mnf.scenes.base import SceneDistances


def per_agent_sums(
    n: int,
    pairs: np.ndarray,
    obstacle_pairs: np.ndarray,
    dist: SceneDistances,
    value_p: np.ndarray,
    value_o: np.ndarray,
    slope_p: np.ndarray,
    slope_o: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Sum ``f(d)`` over each agent's pairs and obstacles, and the gradient of that sum.

    Parameters
    ----------
    n : int
        Number of agents.
    pairs, obstacle_pairs : ndarray
        The scene's ``(P, 2)`` agent pairs and ``(M, 2)`` (agent, obstacle) pairs.
    dist : SceneDistances
        Clearance gradients w.r.t. each agent's own configuration.
    value_p, value_o : ndarray
        ``f(d)`` of every agent pair (P,) and obstacle pair (M,).
    slope_p, slope_o : ndarray
        ``f'(d)`` of the same.

    Returns
    -------
    total : ndarray, shape (N,)
        ``sum_j f(d_ij)`` for each agent i.
    grad : ndarray, shape (N, 2)
        ``sum_j f'(d_ij) grad_i d_ij`` (each agent's own gradient).
    """
    i, j, a = pairs[:, 0], pairs[:, 1], obstacle_pairs[:, 0]
    total = np.bincount(i, value_p, n) + np.bincount(j, value_p, n) + np.bincount(a, value_o, n)
    gi = slope_p[:, None] * dist.pair_grad_i
    gj = slope_p[:, None] * dist.pair_grad_j
    ga = slope_o[:, None] * dist.obstacle_grad
    # bincount per column: the sums of np.add.at, several times faster
    grad = np.stack(
        [
            np.bincount(i, gi[:, k], n) + np.bincount(j, gj[:, k], n) + np.bincount(a, ga[:, k], n)
            for k in range(2)
        ],
        axis=1,
    )
    return total, grad
