"""The direct plan's robots that stall in leg 1 and those trapped at their start.

:func:`rescue_leg1` brings robots that a direct plan's leg 1 leaves stalled onto their
waypoints with the residual-cluster search (``local_cluster``); :func:`boxed_in_starts`
proves that a robot cannot leave its start for its goal at all (its start lies in a
pocket of its own joint space that fixed obstacles close, the goal outside it).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.reachability import Lattice, boxed_in
from astrobot_mnf.coordination.guarded import last_move_step
from astrobot_mnf.coordination.local_cluster import solve_residual
from astrobot_mnf.coordination.outcome import FieldOutcome
from astrobot_mnf.targets import Assignment


def near(model: CollisionModel, robots: np.ndarray) -> np.ndarray:
    """``robots`` (boolean ``(N,)``) and every robot within reach of one of them."""
    rr = model.rr_pairs
    out = robots.copy()
    out[rr[robots[rr[:, 0]] | robots[rr[:, 1]]].ravel()] = True
    return out


def rescue_leg1(model: CollisionModel, leg1: FieldOutcome, w, config) -> FieldOutcome:
    """Leg 1 with the robots it left stalled brought onto their waypoints by the
    residual-cluster search (``local_cluster``).

    A robot that stalls on its way out of the start stays half unfolded, and in leg 2
    its neighbours' targets are blocked. The search starts as soon as every robot
    within two reaches of a stalled one has arrived on its waypoint (folded: room to
    pass; the cluster is the stalled robots and their closest neighbours), the robots
    further out keep moving (they cannot touch the cluster); where a cluster moves a
    robot whose neighbour is still moving the search is appended after leg 1 instead.
    Verification of the whole plan decides as always.
    """
    stuck = np.zeros(model.n_robots, bool)
    stuck[leg1.failed] = True
    arrive = last_move_step(leg1.paths, np.ones(model.n_robots, bool))
    t1 = leg1.steps
    t_s = int(arrive[near(model, near(model, stuck)) & ~stuck].max(initial=0))
    for t in dict.fromkeys((t_s, t1)):  # spliced early; else appended at the end
        path, reached, failure, _ = solve_residual(
            model, w, leg1.has_target, leg1.paths[: t + 1], leg1.reached, leg1.failure, config
        )
        block = path[t + 1 :]
        moved = np.any(block != path[t], axis=(0, 2))
        if t == t1 or not (arrive[near(model, moved) & ~moved] > t).any():
            break
    if not len(block):
        return leg1  # nothing solved: the rounds fold it
    n = max(t1, t + len(block)) + 1
    out = leg1.paths[np.minimum(np.arange(n), t1)].copy()
    out[t + 1 :, moved] = block[np.minimum(np.arange(n - t - 1), len(block) - 1)][:, moved]
    return dataclasses.replace(
        leg1,
        paths=out,
        reached=reached,
        failure=failure,
        convergence_step=last_move_step(out, reached),
    )


def boxed_in_starts(model: CollisionModel, start, goal: Assignment, failed) -> dict:
    """Certificates of the failed robots that provably cannot go from ``start`` to goal.

    A robot whose start is boxed in (:func:`~astrobot_mnf.collision.reachability.boxed_in`:
    the lattice of its own joint space, every other robot away, puts the start in a
    pocket the fold is not in) and whose goal lies in another component of that
    lattice cannot reach its goal whatever the others do. Returns ``{id: certificate}``
    (the certificate's ``to_dict``, ``goal_pocket`` False).
    """
    out = {}
    ids = model.arrays.ids
    for r in np.asarray(failed, dtype=np.intp):
        if not goal.has_target[r]:
            continue
        cert = boxed_in(model, int(r), start[r])
        if cert is None:
            continue
        lat = Lattice(model, int(r), cert.resolution_deg)
        same = lat.label_of(np.stack([start[r], goal.angles[r]]))
        if same[0] != same[1]:
            out[str(int(ids[r]))] = {**cert.to_dict(), "goal_pocket": False}
    return out
