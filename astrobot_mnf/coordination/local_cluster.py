"""The last stage of ``plan_field``: every robot home, or a proof that it cannot be.

When the reverse descent leaves robots with a target ``deadlock``-ed or ``displaced``,
:func:`solve_residual` takes them one small cluster at a time:

1. **certificate**: a robot whose target is boxed in by fixed obstacles
   (:func:`~astrobot_mnf.collision.reachability.boxed_in`, a lattice of its own joint
   space at ``local_resolution_deg``) is ``unreachable``, with the evidence;
2. **cluster**: the other failed robots are grouped into components of neighbouring
   robots; a component's cluster is the component plus the *parkers* (unreachable
   robots whose fold overlaps one of its targets: they must wait somewhere else, at the
   free pose of their own joint space nearest the fold), and at the second search level
   also its closest online neighbours, up to ``local_max_robots`` robots in all; a
   larger cluster is not searched (frozen robots never move);
3. **local plan**: RRT-Connect (``local_search.py``) in the cluster's joint space from
   where the plan ends to the goals (the component's targets, the parkers' poses, the
   neighbours' own end angles), every other robot frozen at its end angles, every edge
   certified by the clearance bound of ``verify``; at most ``local_samples`` samples per
   level;
4. **splice**: the path, cut into the plan's joint steps, is appended to the plan as an
   extra phase (everyone else parked where they ended), and ``plan_field`` verifies the
   whole plan as before.

Fields that end with every robot home never enter this module.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from astrobot_mnf import seeds
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.cluster import Box, ClusterSpace
from astrobot_mnf.collision.pairs import all_clearances
from astrobot_mnf.collision.reachability import boxed_in
from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.local_search import densify, rrt_connect, shortcut
from astrobot_mnf.coordination.outcome import Failure

#: Half-width (rad) of the box a neighbour of the second search level may move in.
NEIGHBOUR_BOX_RAD = float(np.radians(45.0))
#: Lattice (rad) of candidate parking poses of an unreachable robot.
PARK_RES_RAD = float(np.radians(5.0))
#: Clearance (mm) a parking pose keeps from everything at its goal.
PARK_MARGIN_MM = 0.1
#: Shortcut attempts on a found path.
SHORTCUTS = 60
#: The failures the stage takes up (``round-limit`` is a limit the user set: kept).
RESIDUAL = (Failure.DEADLOCK.value, Failure.DISPLACED.value)


def needs_local(failure: np.ndarray) -> bool:
    """Some robot ended ``deadlock``-ed or ``displaced``: the stage has work."""
    return bool(np.isin(np.asarray(failure, dtype=str), RESIDUAL).any())


@dataclass
class LocalReport:
    """What the residual stage did (``strategy["local"]`` of the outcome)."""

    solved: list = field(default_factory=list)
    unreachable: list = field(default_factory=list)
    failing: list = field(default_factory=list)
    certificates: dict = field(default_factory=dict)
    clusters: list = field(default_factory=list)
    samples: int = 0
    steps: int = 0
    wall_s: float = 0.0

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return {
            "solved": self.solved,
            "unreachable": self.unreachable,
            "still_failing": self.failing,
            "certificates": self.certificates,
            "clusters": self.clusters,
            "samples": self.samples,
            "steps": self.steps,
            "wall_s": self.wall_s,
        }


def _limits(model: CollisionModel, robots: np.ndarray) -> Box:
    arr = model.arrays
    lo = np.stack([arr.alpha_limits[robots, 0], arr.beta_limits[robots, 0]], axis=1)
    hi = np.stack([arr.alpha_limits[robots, 1], arr.beta_limits[robots, 1]], axis=1)
    return Box(lo.astype(float), hi.astype(float))


def _components(model: CollisionModel, robots: np.ndarray) -> list[np.ndarray]:
    """Groups of ``robots`` linked by neighbour pairs, in order of their first robot."""
    inside = np.zeros(model.n_robots, bool)
    inside[robots] = True
    rr = model.rr_pairs[inside[model.rr_pairs].all(axis=1)]
    n = model.n_robots
    # imported here: scipy.sparse loads scipy.linalg, which the first kernel load avoids
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(len(rr)), (rr[:, 0], rr[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    groups: dict[int, list[int]] = {}
    for r in np.sort(robots):
        groups.setdefault(int(label[r]), []).append(int(r))
    return [np.array(g, dtype=np.intp) for g in groups.values()]


def _parkers(model, goal: np.ndarray, comp: np.ndarray, unreachable: np.ndarray):
    """Unreachable robots whose end angles overlap a robot of ``comp`` at its target."""
    c = all_clearances(model, goal)
    bad = model.rr_pairs[c.rr < 0]
    inside = np.zeros(model.n_robots, bool)
    inside[comp] = True
    others = np.concatenate([bad[inside[bad[:, 0]], 1], bad[inside[bad[:, 1]], 0]])
    return np.unique(others[unreachable[others]])


def _parking_pose(model: CollisionModel, goal: np.ndarray, robot: int) -> np.ndarray | None:
    """The free pose of ``robot`` nearest its fold with everyone else at ``goal``."""
    box = _limits(model, np.array([robot]))
    axes = [np.arange(box.lo[0, k], box.hi[0, k] + 1e-12, PARK_RES_RAD) for k in (0, 1)]
    cand = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 1, 2)
    space = ClusterSpace(model, goal, np.array([robot]))
    ok = np.all(space.clearances(cand) > PARK_MARGIN_MM, axis=1)
    if not ok.any():
        return None
    fold = model.arrays.parked[robot]
    d = np.abs(cand[ok, 0] - fold).max(axis=1)
    return cand[ok][int(np.argmin(d))][0]


def _neighbours(model: CollisionModel, final: np.ndarray, robots: np.ndarray, most: int):
    """The ``most`` online neighbours of ``robots`` closest to them at ``final`` (the
    smallest pair clearance first, then robot index)."""
    inside = np.zeros(model.n_robots, bool)
    inside[robots] = True
    rr = model.rr_pairs
    sel = inside[rr[:, 0]] ^ inside[rr[:, 1]]
    other = np.where(inside[rr[sel, 0]], rr[sel, 1], rr[sel, 0])
    c = all_clearances(model, final).rr[sel]
    keep = model.online[other]
    other, c = other[keep], c[keep]
    order = np.lexsort((other, c))
    _, first = np.unique(other[order], return_index=True)
    ranked = other[order][np.sort(first)]
    return ranked[: max(most, 0)]


def _plan_cluster(model, final, goal, core, config, rng, note) -> np.ndarray | None:
    """RRT-Connect for ``core`` (then with its closest neighbours, up to
    ``local_max_robots`` in all): the dense (S+1, k, 2) path of the cluster it solved
    (``note["robots"]`` its indices), or None."""
    if len(core) > config.local_max_robots:
        note["too_large"] = True  # the effort bound: larger clusters are not searched
        return None
    levels = [core]
    near = _neighbours(model, final, core, config.local_max_robots - len(core))
    if near.size:
        levels.append(np.concatenate([core, near]))
    for cluster in levels:
        box = _limits(model, cluster)
        free = ~np.isin(cluster, core)  # neighbours: near their own end angles
        box.lo[free] = np.maximum(box.lo[free], goal[cluster[free]] - NEIGHBOUR_BOX_RAD)
        box.hi[free] = np.minimum(box.hi[free], goal[cluster[free]] + NEIGHBOUR_BOX_RAD)
        space = ClusterSpace(model, final, cluster)
        start, end = final[cluster], goal[cluster]
        if not space.free(np.stack([start, end])).all():
            note["levels"].append({"robots": len(cluster), "samples": 0, "invalid_goal": True})
            continue
        path, n = rrt_connect(space, start, end, box, config.local_samples, rng)
        note["levels"].append({"robots": len(cluster), "samples": n})
        note["samples"] += n
        if path is not None:
            note["robots"] = cluster
            return densify(shortcut(space, path, SHORTCUTS, rng), config.max_step_rad)
    return None


def solve_residual(
    model: CollisionModel,
    targets: np.ndarray,
    has_target: np.ndarray,
    path: np.ndarray,
    reached: np.ndarray,
    failure: np.ndarray,
    config: RunConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, LocalReport]:
    """Solve or certify the failed robots of a reverse plan (see the module docstring).

    Parameters
    ----------
    model : CollisionModel
    targets : ndarray, shape (N, 2)
        Target angles (rad).
    has_target, reached : ndarray of bool, shape (N,)
    path : ndarray, shape (T+1, N, 2)
        The plan so far (fold to targets).
    failure : ndarray of str, shape (N,)
        Failure reasons; updated in a copy.
    config : RunConfig
        ``local_samples``, ``local_resolution_deg``, ``step_deg``, ``seed``.

    Returns
    -------
    path, reached, failure, report
        The plan with the local phases appended, and what was done.
    """
    t0 = time.perf_counter()
    report = LocalReport()
    reached, failure = reached.copy(), failure.copy()
    ids = model.arrays.ids
    residual = np.isin(np.asarray(failure, dtype=str), RESIDUAL)
    todo = np.flatnonzero(has_target & ~reached & model.online & residual)
    unreachable = np.zeros(model.n_robots, bool)
    for r in todo:
        cert = boxed_in(model, int(r), targets[r], config.local_resolution_deg)
        if cert is not None:
            unreachable[r] = True
            failure[r] = Failure.UNREACHABLE
            report.certificates[str(int(ids[r]))] = cert.to_dict()
    rng = seeds.field_stream(config.seed, seeds.LOCAL)
    phases = [path]
    final = np.array(path[-1], dtype=float)
    for comp in _components(model, todo[~unreachable[todo]]):
        goal = final.copy()
        goal[comp] = targets[comp]
        parkers = _parkers(model, goal, comp, unreachable)
        note = {"component": [int(ids[r]) for r in comp], "samples": 0, "levels": []}
        note["parkers"] = [int(ids[p]) for p in parkers]
        poses = [_parking_pose(model, goal, int(p)) for p in parkers]
        dense = None
        if all(p is not None for p in poses):
            goal[parkers] = np.array(poses).reshape(-1, 2)
            core = np.concatenate([comp, parkers]).astype(np.intp)
            dense = _plan_cluster(model, final, goal, core, config, rng, note)
        report.samples += note["samples"]
        note["solved"] = dense is not None
        if dense is not None:
            block = np.repeat(final[None], len(dense) - 1, axis=0)
            block[:, note.pop("robots")] = dense[1:]
            phases.append(block)
            final = block[-1].copy()
            reached[comp] = True
            failure[comp] = ""
            report.steps += len(block)
            note["steps"] = len(block)
        report.clusters.append(note)
    report.solved = [int(ids[r]) for r in todo if reached[r]]
    report.unreachable = [int(ids[r]) for r in todo if unreachable[r]]
    report.failing = [int(ids[r]) for r in todo if not reached[r] and not unreachable[r]]
    report.wall_s = time.perf_counter() - t0
    out = np.concatenate(phases) if len(phases) > 1 else path
    return out, reached, failure, report
