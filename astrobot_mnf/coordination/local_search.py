"""RRT-Connect in the joint space of a small cluster of robots, everyone else frozen.

:func:`rrt_connect` is RRT-Connect (Kuffner & LaValle 2000; OMPL's ``RRTConnect``): two
trees, from the start and from the goal, grown towards uniform samples of the search
box and greedily connected. Every edge is accepted only when
:meth:`~astrobot_mnf.collision.cluster.ClusterSpace.edge_free` certifies it, so a path
found is collision-free between its waypoints too. It is probabilistically complete in
the box (a path that exists is found with probability tending to one as the samples
grow), bounded here by a number of samples. :func:`shortcut` removes detours;
:func:`densify` cuts the path into the plan's joint steps.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.collision.cluster import Box, ClusterSpace

#: Longest RRT extension (rad, max over joints) of one tree step.
EXTEND_RAD = float(np.radians(10.0))


class Tree:
    """One RRT tree: nodes (flattened cluster configurations) and parent links."""

    def __init__(self, root: np.ndarray):
        self.nodes = [root.ravel()]
        self.parent = [-1]
        self._arr = root.ravel()[None]

    def nearest(self, q: np.ndarray) -> int:
        d = np.abs(self._arr - q.ravel()).max(axis=1)
        return int(np.argmin(d))

    def add(self, q: np.ndarray, parent: int) -> int:
        self.nodes.append(q.ravel())
        self.parent.append(parent)
        self._arr = np.vstack([self._arr, q.ravel()[None]])
        return len(self.nodes) - 1

    def branch(self, node: int) -> list[np.ndarray]:
        """Configurations from the root to ``node``."""
        out = []
        while node >= 0:
            out.append(self.nodes[node])
            node = self.parent[node]
        return out[::-1]


def _steer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    step = np.abs(b - a).max()
    return b if step <= EXTEND_RAD else a + (b - a) * (EXTEND_RAD / step)


def _extend(space: ClusterSpace, tree: Tree, q: np.ndarray) -> tuple[int, bool]:
    """One step of ``tree`` towards ``q``: (new node or -1, whether it reached ``q``)."""
    near = tree.nearest(q)
    a = tree.nodes[near].reshape(space.k, 2)
    new = _steer(a, q.reshape(space.k, 2))
    if not space.edge_free(a, new):
        return -1, False
    return tree.add(new, near), bool(np.array_equal(new, q.reshape(space.k, 2)))


def rrt_connect(
    space: ClusterSpace,
    start: np.ndarray,
    goal: np.ndarray,
    box: Box,
    max_samples: int,
    rng: np.random.Generator,
) -> tuple[list[np.ndarray] | None, int]:
    """RRT-Connect from ``start`` to ``goal`` (k, 2) inside ``box``.

    Returns the path (a list of (k, 2) waypoints, every edge certified by
    :meth:`ClusterSpace.edge_free`) or ``None``, and the number of samples drawn.
    The straight edge is tried first (no sample).
    """
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    if space.edge_free(start, goal):
        return [start, goal], 0
    trees = [Tree(start), Tree(goal)]
    for n in range(1, max_samples + 1):
        a, b = trees[(n + 1) % 2], trees[n % 2]
        sample = rng.uniform(box.lo, box.hi)
        node, _ = _extend(space, a, sample)
        if node < 0:
            continue
        target = a.nodes[node]
        while True:  # connect: b grows towards the new node until it is blocked or there
            other, hit = _extend(space, b, target)
            if other < 0:
                break
            if hit:
                ends = a.branch(node), b.branch(other)
                fwd = ends if a is trees[0] else ends[::-1]
                path = fwd[0] + fwd[1][::-1][1:]
                return [p.reshape(space.k, 2) for p in path], n
    return None, max_samples


def shortcut(
    space: ClusterSpace, path: list[np.ndarray], tries: int, rng: np.random.Generator
) -> list[np.ndarray]:
    """Replace sub-paths by straight certified edges (random pairs of waypoints)."""
    path = list(path)
    for _ in range(tries):
        if len(path) < 3:
            break
        i, j = sorted(rng.choice(len(path), 2, replace=False))
        if j - i > 1 and space.edge_free(path[i], path[j]):
            path = path[: i + 1] + path[j:]
    return path


def densify(path: list[np.ndarray], step: float) -> np.ndarray:
    """The waypoints of ``path`` joined by moves of at most ``step`` rad per joint.

    Returns an array (S+1, k, 2) from the first waypoint to the last, each waypoint
    kept exactly (the intervals lie on the certified edges).
    """
    out = [path[0][None]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, int(np.ceil(np.abs(b - a).max() / step)))
        t = np.arange(1, n + 1)[:, None, None] / n
        seg = a[None] + t * (b - a)[None]
        seg[-1] = b
        out.append(seg)
    return np.concatenate(out)
