"""Critical points of agents' confined functions on one shared grid of the whole scene.

The paper's scenarios need a grid fine enough for their narrowest gaps; one grid of the
scene, shared by every agent's search (each agent reads a window of it), costs far less
than a grid per agent. :class:`GridCriticalPointFinder` is the
:class:`~astrobot_mnf.potentials.confinement.CriticalPointFinder` on that grid.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.potentials.confined import inverse_square, wall_clearances, wall_repulsion
from astrobot_mnf.potentials.confinement import AgentField, CriticalPointFinder


class SceneGrid:
    """The repulsion sum of every object of a point scene on one regular grid.

    With the other agents frozen at their targets (as Algorithm 1 passes Q^t),
    agent i's repulsion sum at x is the sum over all obstacles and all targets
    *minus* its own target's term; computing the total once serves every agent
    (one ``O(grid * objects)`` pass instead of one per agent).

    Parameters
    ----------
    scene : PointScene
        Needs ``area``, ``targets``, ``obstacles``, ``agent_radius``, ``obstacle_radius``.
    spacing : float
        Grid spacing (> 0); it should be a fraction of the narrowest gap.
    d_floor : float
        Clearance floor of the 1/d^2 terms (as in ``MNFParams.d_floor``).
    walls : bool
        Whether the four walls of the area are obstacles too (``MNF(walls=True)``):
        their 1/d^2 terms join every agent's sum, and a point within an agent radius
        of a wall is in contact.
    """

    def __init__(
        self, scene, spacing: float, d_floor: float, chunk: int = 20000, walls: bool = False
    ):
        width, height = scene.area
        self.xs = np.linspace(0.0, width, int(np.ceil(width / spacing)) + 1)
        self.ys = np.linspace(0.0, height, int(np.ceil(height / spacing)) + 1)
        self.spacing = float(max(self.xs[1] - self.xs[0], self.ys[1] - self.ys[0]))
        self.d_floor = float(d_floor)
        self.scene = scene
        self.centres = np.concatenate([scene.targets, scene.obstacles])
        self.radii = np.concatenate(
            [
                np.full(len(scene.targets), 2.0 * scene.agent_radius),
                scene.agent_radius + scene.obstacle_radius,
            ]
        )
        pts = np.stack(np.meshgrid(self.xs, self.ys, indexing="ij"), axis=-1).reshape(-1, 2)
        rsum = np.empty(len(pts))
        contact = np.empty(len(pts), dtype=np.int32)
        cx, cy = self.centres[:, 0], self.centres[:, 1]
        for s in range(0, len(pts), chunk):  # chunks keep the (K, objects) block small
            px, py = pts[s : s + chunk, 0:1], pts[s : s + chunk, 1:2]
            d = np.sqrt((px - cx) ** 2 + (py - cy) ** 2) - self.radii
            rsum[s : s + chunk] = np.sum(inverse_square(np.maximum(d, self.d_floor))[0], axis=1)
            contact[s : s + chunk] = np.count_nonzero(d <= 0, axis=1)
        if walls:
            lower, upper = np.zeros(2), np.array([width, height])
            wsum, _ = wall_repulsion(pts, lower, upper, scene.agent_radius, self.d_floor)
            rsum += wsum
            low, high = wall_clearances(pts, lower, upper, scene.agent_radius)
            contact += np.count_nonzero(low <= 0, axis=1) + np.count_nonzero(high <= 0, axis=1)
        self.shape = (len(self.xs), len(self.ys))
        self.rsum = rsum.reshape(self.shape)
        self.contact = contact.reshape(self.shape)

    def subsampled(self, step: int) -> SceneGrid:
        """The same grid keeping every ``step``-th point per dimension (values are exact)."""
        out = object.__new__(SceneGrid)
        out.__dict__.update(self.__dict__)
        out.xs, out.ys = self.xs[::step], self.ys[::step]
        out.rsum, out.contact = self.rsum[::step, ::step], self.contact[::step, ::step]
        out.shape = out.rsum.shape
        out.spacing = float(max(out.xs[1] - out.xs[0], out.ys[1] - out.ys[0]))
        return out

    def window(self, i: int, lo: np.ndarray, hi: np.ndarray):
        """Agent ``i``'s grid points, repulsion sum and free mask inside ``[lo, hi]``.

        Returns
        -------
        points : ndarray, shape (gx, gy, 2)
        rsum : ndarray, shape (gx, gy)
            Sum of 1/d^2 over every object but agent i's own target.
        free : ndarray, shape (gx, gy), bool
            No contact with any of those objects.
        edges : tuple of 4 bool
            Whether the window's low-x, high-x, low-y, high-y side is the scene boundary.
        """
        ix = np.flatnonzero((self.xs >= lo[0] - 1e-12) & (self.xs <= hi[0] + 1e-12))
        iy = np.flatnonzero((self.ys >= lo[1] - 1e-12) & (self.ys <= hi[1] + 1e-12))
        sx, sy = slice(ix[0], ix[-1] + 1), slice(iy[0], iy[-1] + 1)
        pts = np.stack(np.meshgrid(self.xs[sx], self.ys[sy], indexing="ij"), axis=-1)
        own = nm.norm(pts - self.centres[i], axis=-1) - self.radii[i]
        rsum = self.rsum[sx, sy] - inverse_square(np.maximum(own, self.d_floor))[0]
        free = (self.contact[sx, sy] - (own <= 0)) == 0
        edges = (ix[0] == 0, ix[-1] == len(self.xs) - 1, iy[0] == 0, iy[-1] == len(self.ys) - 1)
        return pts, rsum, free, edges


class GridCriticalPointFinder(CriticalPointFinder):
    """:class:`CriticalPointFinder` on a window of a shared :class:`SceneGrid`.

    Differences from the base class: the grid is the scene grid (spacing set by
    the caller, independent of the window size), the window border counts as a
    candidate where it is the scene boundary (a minimum against a wall stops a
    descent that is clipped to the box just as well), and only non-target minima
    outside one grid spacing of the target are reported.
    """

    def __init__(self, field: AgentField, grid: SceneGrid):
        self.field = field
        pts, rsum, free, edges = grid.window(field.agent, field.lo, field.hi)
        self.shape = rsum.shape
        self.points = pts.reshape(-1, 2)
        self.spacing = grid.spacing
        e = self.points - field.scene.targets[field.agent]
        self.en2 = np.einsum("ij,ij->i", e, e)
        self.log_en = 0.5 * nm.log(self.en2)
        self.rsum = rsum.reshape(-1)
        self.free = free.reshape(-1)
        # Padding: +inf beyond a scene boundary (a wall minimum counts), -inf beyond an
        # inner window edge (the field continues there, so no minimum is claimed).
        self.pad = [np.inf if edge else -np.inf for edge in edges]

    def values(self, alpha: float) -> np.ndarray:
        """psi_i on the window grid at ``alpha`` (+inf inside objects), shape ``self.shape``."""
        p = self.field.params
        rep = (p.lambda2 / alpha) * nm.exp(self.log_en / alpha) * self.rsum
        v = (p.lambda1 + p.lambda3 * self.field.peer) * self.en2 + rep
        return np.where(self.free, v, np.inf).reshape(self.shape)

    def find(self, alpha: float, refine: bool = True) -> np.ndarray:
        """Non-target local minima of psi_i at ``alpha``, shape (C, 2)."""
        v = self.values(alpha)
        gx, gy = self.shape
        padded = np.empty((gx + 2, gy + 2))
        padded[1:-1, 1:-1] = v
        padded[0, :], padded[-1, :] = self.pad[0], self.pad[1]
        padded[:, 0], padded[:, -1] = self.pad[2], self.pad[3]
        # A point is a discrete minimum if it equals the 3x3 minimum around it (ties
        # count, which at worst reports a flat spot) and lies in free space.
        rows = np.minimum(np.minimum(padded[:-2], padded[1:-1]), padded[2:])
        low = np.minimum(np.minimum(rows[:, :-2], rows[:, 1:-1]), rows[:, 2:])
        is_min = np.isfinite(v) & (v <= low)
        flat = np.flatnonzero(is_min.reshape(-1))
        t = self.field.scene.targets[self.field.agent]
        starts = self.points[flat]
        starts = starts[np.linalg.norm(starts - t, axis=1) > 2.0 * self.spacing]
        return self._refine(starts, alpha) if refine else starts
