"""The assignment problem of one pointing: candidates, blocks, fold hits, conflicts.

:func:`build_problem` runs the geometric work once; the solvers (:mod:`.ilp`,
:mod:`.greedy`) and the plannability loop then only read the arrays of a
:class:`Problem`. A *choice* is an integer array of candidate indices.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from astrobot_mnf.assignment.candidates import Candidates, find_candidates
from astrobot_mnf.assignment.catalog import Catalog
from astrobot_mnf.assignment.conflicts import candidate_conflicts, static_blocks
from astrobot_mnf.collision.model import Geometry
from astrobot_mnf.collision.reachability import boxed_in_mask

#: Extra clearance (mm) a chosen configuration keeps from everything it may touch;
#: absorbs the rounding of the written targets file (9 decimals).
DEFAULT_MARGIN_MM = 1e-6
#: Why a candidate cannot be used at all (besides the static blocks of conflicts.py).
BLOCK_FOLD = "fold_of_unassignable"
#: The robot at the candidate is boxed in by fixed obstacles: it could never fold
#: from there, so never reach it (``collision/reachability.py``).
BLOCK_BOXED = "boxed_in"


@dataclass
class Problem:
    """Everything the solvers need, built once per catalog.

    Attributes
    ----------
    model : CollisionModel
    catalog : Catalog
    cands : Candidates
    geometry : Geometry
        Capsule axes of every candidate.
    block : ndarray of object, shape (C,)
        ``""`` for usable candidates, else why not (``obstacle``, ``offline_robot``,
        ``boundary``, ``boxed_in``, ``fold_of_unassignable``).
    fold_hits : ndarray of int, shape (H, 2)
        ``(candidate, robot)``: choosing the candidate requires that robot to get a
        target (it would otherwise stand folded in the way).
    conflicts : ndarray of int, shape (E, 2)
        Pairs of usable candidates of different robots that touch.
    timings : dict
        Wall seconds of each build stage.
    cache : dict
        Derived data the solvers build once (the constraint matrix).
    """

    model: object
    catalog: Catalog
    cands: Candidates
    geometry: Geometry
    block: np.ndarray
    fold_hits: np.ndarray
    conflicts: np.ndarray
    timings: dict = field(default_factory=dict)
    cache: dict = field(default_factory=dict, repr=False)

    @property
    def usable(self) -> np.ndarray:
        """Boolean ``(C,)``: the candidate can be chosen."""
        return self.block == ""

    @property
    def n_robots(self) -> int:
        return self.model.n_robots

    def neighbours_of(self, cand: np.ndarray) -> np.ndarray:
        """Candidates in conflict with any of ``cand`` (boolean ``(C,)``)."""
        mask = np.zeros(len(self.cands), bool)
        sel = np.zeros(len(self.cands), bool)
        sel[cand] = True
        e = self.conflicts
        mask[e[sel[e[:, 0]], 1]] = True
        mask[e[sel[e[:, 1]], 0]] = True
        return mask

    def counts(self) -> dict:
        """The sizes every assignment report starts with: catalog, reachable targets,
        candidates, usable candidates, conflicts."""
        c = self.cands
        return {
            "catalog": len(self.catalog),
            "reachable": int(len(np.unique(c.target[self.usable]))),
            "candidates": int(len(c)),
            "usable_candidates": int(self.usable.sum()),
            "conflicts": int(len(self.conflicts)),
        }

    def weight_of(self, choice: np.ndarray) -> float:
        """Total weight of a choice."""
        return float(self.cands.weight[choice].sum())


def build_problem(model, catalog: Catalog, margin: float = DEFAULT_MARGIN_MM) -> Problem:
    """Candidates, blocks, fold hits and conflicts of ``catalog`` on ``model``.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout (its buffer is the one planned with).
    catalog : Catalog
    margin : float
        Clearances below this (mm) count as contact.

    Returns
    -------
    Problem
    """
    t = {"start": time.perf_counter()}
    cands = find_candidates(model, catalog)
    t["candidates"] = time.perf_counter()
    geom = model.geometry(cands.robot, cands.angles)
    block, fold_hits = static_blocks(model, cands.robot, geom, margin)
    _block_boxed_in(model, cands, block)
    _cascade(cands, block, fold_hits, model.n_robots)
    t["blocks"] = time.perf_counter()
    conflicts = candidate_conflicts(model, cands.robot, geom, block == "", margin)
    t["conflicts"] = time.perf_counter()
    keep = block[fold_hits[:, 0]] == "" if len(fold_hits) else np.zeros(0, bool)
    timings = {
        "candidates_s": t["candidates"] - t["start"],
        "blocks_s": t["blocks"] - t["candidates"],
        "conflicts_s": t["conflicts"] - t["blocks"],
    }
    return Problem(model, catalog, cands, geom, block, fold_hits[keep], conflicts, timings)


def _block_boxed_in(model, cands: Candidates, block: np.ndarray) -> None:
    """Block the usable candidates from which the robot provably cannot fold."""
    usable = np.flatnonzero(block == "")
    boxed = boxed_in_mask(model, cands.robot[usable], cands.angles[usable])
    block[usable[boxed]] = BLOCK_BOXED


def _cascade(cands: Candidates, block: np.ndarray, fold_hits: np.ndarray, n: int) -> None:
    """Block candidates that need a neighbour moved that has no usable candidate."""
    while len(fold_hits):
        movable = np.zeros(n, bool)
        movable[cands.robot[block == ""]] = True
        bad = fold_hits[(block[fold_hits[:, 0]] == "") & ~movable[fold_hits[:, 1]], 0]
        if not bad.size:
            return
        block[bad] = BLOCK_FOLD


def violations(problem: Problem, choice: np.ndarray) -> list[str]:
    """What makes ``choice`` invalid (empty list: a valid assignment).

    Checked: usable candidates only, one target per robot, one robot per target,
    no conflicting pair, and every fold hit's robot has a target.
    """
    c = problem.cands
    choice = np.asarray(choice, dtype=np.intp)
    out = []
    if (problem.block[choice] != "").any():
        out.append("unusable candidate chosen")
    if len(np.unique(c.robot[choice])) != len(choice):
        out.append("a robot has two targets")
    if len(np.unique(c.target[choice])) != len(choice):
        out.append("a target has two robots")
    sel = np.zeros(len(c), bool)
    sel[choice] = True
    e = problem.conflicts
    if len(e) and (sel[e[:, 0]] & sel[e[:, 1]]).any():
        out.append("two chosen candidates collide")
    busy = np.zeros(problem.n_robots, bool)
    busy[c.robot[choice]] = True
    fh = problem.fold_hits
    if len(fh) and (sel[fh[:, 0]] & ~busy[fh[:, 1]]).any():
        out.append("a chosen candidate touches the fold of a robot without a target")
    return out
