"""A chosen assignment as ordinary targets: in memory and as a targets file.

The file is the ordinary targets format (``docs/formats.md``) with a ``fiber``
column (the named fiber that observes the row; empty for the default tip) and
one extra ``catalog_id`` column (CSV) or key (JSON) per row, which the targets
reader accepts and ignores, so ``astrobot-mnf LAYOUT --targets FILE`` plans it. A row
gives the fiber position ``x, y`` when the default fiber is used on the elbow
branch that the targets reader would pick itself; otherwise it gives the joint
angles ``alpha, beta`` (deg), so that exactly the chosen configuration is planned.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from astrobot_mnf import kinematics as kin
from astrobot_mnf.assignment.fibers import DEFAULT_FIBER
from astrobot_mnf.assignment.problem import Problem
from astrobot_mnf.targets.io import Targets, write_target_rows

#: Angles closer than this (rad) count as the configuration the reader would pick.
SAME_ANGLES_RAD = 1e-9


def to_targets(problem: Problem, choice: np.ndarray) -> Targets:
    """The chosen candidates as :class:`~astrobot_mnf.targets.Targets` given as angles."""
    c = problem.cands
    choice = np.sort(np.asarray(choice, dtype=np.intp))
    choice = choice[np.argsort(c.robot[choice], kind="stable")]
    arr = problem.model.arrays
    return Targets(
        robot_ids=arr.ids[c.robot[choice]].copy(),
        xy=np.full((len(choice), 2), np.nan),
        angles=c.angles[choice].copy(),
        layout_name=problem.model.layout.name,
    )


def _as_xy(problem: Problem, choice: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fiber positions of the chosen rows and whether each may be written as x/y."""
    c = problem.cands
    arr = problem.model.arrays
    xy = problem.catalog.xy[c.target[choice]]
    full = arr.base.copy()
    full[c.robot[choice]] = xy
    ik, ok = kin.inverse(arr, full)
    rows = c.robot[choice]
    default = np.array([c.fibers.names[f] == DEFAULT_FIBER for f in c.fiber[choice]], bool)
    same = ok[rows] & np.all(np.abs(ik[rows] - c.angles[choice]) < SAME_ANGLES_RAD, axis=1)
    return xy, default & same


def target_rows(problem: Problem, choice: np.ndarray) -> list[dict]:
    """One dict per chosen candidate, sorted by robot id: the rows of the targets file."""
    c = problem.cands
    choice = np.asarray(choice, dtype=np.intp)
    ids = problem.model.arrays.ids
    choice = choice[np.argsort(ids[c.robot[choice]], kind="stable")]
    xy, use_xy = _as_xy(problem, choice)
    named = any(n != DEFAULT_FIBER for n in c.fibers.names)
    rows = []
    for k, a in enumerate(choice.tolist()):
        row = {"robot": int(ids[c.robot[a]])}
        if use_xy[k]:
            row["x"], row["y"] = round(float(xy[k, 0]), 9), round(float(xy[k, 1]), 9)
        else:
            row["alpha"] = round(math.degrees(c.angles[a, 0]), 9)
            row["beta"] = round(math.degrees(c.angles[a, 1]), 9)
        if named:
            row["fiber"] = c.fibers.names[c.fiber[a]]
        row["catalog_id"] = str(problem.catalog.ids[c.target[a]])
        rows.append(row)
    return rows


def write_targets(problem: Problem, choice: np.ndarray, path: str | Path) -> int:
    """Write the assignment as a targets file (CSV for ``.csv``, else JSON); returns rows."""
    path = Path(path)
    rows = target_rows(problem, choice)
    layout = problem.model.layout
    write_target_rows(rows, path, layout.name, layout.n_robots)
    return len(rows)


def assignment_records(problem: Problem, choice: np.ndarray) -> list[dict]:
    """Per chosen candidate (by robot id): robot, catalog id, fiber, type, priority, weight."""
    c, cat = problem.cands, problem.catalog
    ids = problem.model.arrays.ids
    choice = np.asarray(choice, dtype=np.intp)
    choice = choice[np.argsort(ids[c.robot[choice]], kind="stable")]
    t = c.target[choice]
    return [
        {
            "robot": int(ids[r]),
            "catalog_id": str(cat.ids[k]),
            "fiber": c.fibers.names[f],
            "type": str(cat.type[k]),
            "priority": int(cat.priority[k]),
            "weight": float(cat.weight[k]),
        }
        for r, k, f in zip(
            c.robot[choice].tolist(), t.tolist(), c.fiber[choice].tolist(), strict=True
        )
    ]
