"""Point agents (optionally discs) and disc obstacles in a rectangle: the paper's setting."""

from __future__ import annotations

import numpy as np

from astrobot_mnf.errors import InputError
from astrobot_mnf.scenes.base import Scene, SceneDistances


def _as_points(name: str, value, allow_empty: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.size == 0 and allow_empty:
        return np.zeros((0, 2))
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)):
        raise InputError(f"{name}: expected a finite (n, 2) array, got shape {arr.shape}")
    return arr


class PointScene(Scene):
    """N disc agents and M disc obstacles in the rectangle ``[0, width] x [0, height]``.

    The clearance of a pair is the centre distance minus both radii, so with
    ``agent_radius=0`` and point obstacles it is the paper's ``|q_i - q_j|``.

    Parameters
    ----------
    targets : array_like, shape (N, 2)
        Target position of each agent.
    obstacles : array_like, shape (M, 2)
        Obstacle centres (may be empty).
    area : (float, float)
        Width and height of the rectangle.
    agent_radius : float
        Radius of every agent (>= 0).
    obstacle_radius : float or array_like, shape (M,)
        Radius of each obstacle (>= 0).

    Notes
    -----
    Every agent is paired with every other agent and every obstacle: at the
    paper's sizes (<= 100 agents, 50 obstacles) the all-pairs arrays are small.
    """

    def __init__(self, targets, obstacles, area, agent_radius=0.0, obstacle_radius=0.0):
        self.targets = _as_points("targets", targets)
        self.obstacles = _as_points("obstacles", obstacles, allow_empty=True)
        try:
            width, height = (float(a) for a in area)
        except (TypeError, ValueError) as exc:
            raise InputError(f"area: expected (width, height), got {area!r}") from exc
        if not (width > 0 and height > 0):
            raise InputError(f"area: width and height must be > 0, got {area!r}")
        if not agent_radius >= 0:
            raise InputError(f"agent_radius: must be >= 0, got {agent_radius!r}")
        orad = np.broadcast_to(np.asarray(obstacle_radius, dtype=float), (len(self.obstacles),))
        if np.any(~(orad >= 0)):
            raise InputError("obstacle_radius: must be >= 0")
        self.area = (width, height)
        self.agent_radius = float(agent_radius)
        self.obstacle_radius = orad.copy()
        n, m = len(self.targets), len(self.obstacles)
        self.lower = np.zeros((n, 2))
        self.upper = np.tile([width, height], (n, 1))
        iu, ju = np.triu_indices(n, k=1)
        self.pairs = np.stack([iu, ju], axis=1).astype(np.intp)
        ai, oj = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
        self.obstacle_pairs = np.stack([ai.ravel(), oj.ravel()], axis=1).astype(np.intp)

    def distances(self, q: np.ndarray) -> SceneDistances:
        """Centre distance minus radii for every pair, with unit-normal gradients."""
        q = np.asarray(q, dtype=float)
        dv = q[self.pairs[:, 0]] - q[self.pairs[:, 1]]
        dn = np.linalg.norm(dv, axis=1)
        # Coincident centres have no defined direction; any unit vector will do.
        u = np.divide(dv, dn[:, None], out=np.tile([1.0, 0.0], (len(dn), 1)), where=dn[:, None] > 0)
        ov = q[self.obstacle_pairs[:, 0]] - self.obstacles[self.obstacle_pairs[:, 1]]
        on = np.linalg.norm(ov, axis=1)
        uo = np.divide(
            ov, on[:, None], out=np.tile([1.0, 0.0], (len(on), 1)), where=on[:, None] > 0
        )
        return SceneDistances(
            pair=dn - 2.0 * self.agent_radius,
            pair_grad_i=u,
            pair_grad_j=-u,
            obstacle=on - self.agent_radius - self.obstacle_radius[self.obstacle_pairs[:, 1]],
            obstacle_grad=uo,
        )

    def confinement_radius(self) -> np.ndarray:
        """Clearance from each target to the nearest obstacle or other agent's target."""
        t = self.targets
        n = len(t)
        r = np.full(n, np.inf)
        if n > 1:
            dt = np.linalg.norm(t[:, None, :] - t[None, :, :], axis=2) - 2 * self.agent_radius
            np.fill_diagonal(dt, np.inf)
            r = np.minimum(r, dt.min(axis=1))
        if len(self.obstacles):
            do = (
                np.linalg.norm(t[:, None, :] - self.obstacles[None, :, :], axis=2)
                - self.agent_radius
                - self.obstacle_radius[None, :]
            )
            r = np.minimum(r, do.min(axis=1))
        return r

    def probe(self, i, qi, q):
        """Vectorized clearances of agent ``i`` at trial configurations; see Scene.probe."""
        qi = np.atleast_2d(np.asarray(qi, dtype=float))
        others = np.delete(np.arange(self.n_agents), i)
        centres = np.concatenate([np.asarray(q, dtype=float)[others], self.obstacles])
        radii = np.concatenate([np.full(others.size, self.agent_radius), self.obstacle_radius])
        v = qi[:, None, :] - centres[None, :, :]
        n = np.linalg.norm(v, axis=2)
        g = np.divide(v, n[..., None], out=np.zeros_like(v), where=n[..., None] > 0)
        return n - self.agent_radius - radii[None, :], g
