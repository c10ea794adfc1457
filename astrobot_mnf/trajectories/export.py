"""Exported trajectories: the positioner controller's JSON and the result file's group.

JSON (``astrobot-mnf run --trajectories FILE.json``), the shape the SDSS-V
positioner controller takes: one entry per online robot, keyed by its id (a JSON
string), each joint a list of ``[angle_deg, time_s]`` points::

    {"12": {"alpha": [[0.0, 0.0], [0.0, 1.2], [87.5, 4.1]],
            "beta": [[180.0, 0.0], [121.3, 2.0]]}, ...}

HDF5 (group ``trajectories`` of the result file): ``robot_ids`` (N,), and per joint
``alpha_points`` / ``beta_points`` (P, 2) rows ``(angle_deg, time_s)`` with
``alpha_offsets`` / ``beta_offsets`` (N+1,): robot ``k``'s rows are
``points[offsets[k]:offsets[k+1]]``. The group's ``report_json`` attribute is the
verification report (:func:`astrobot_mnf.trajectories.build.build_trajectories`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from astrobot_mnf.atomic import write_text_atomic
from astrobot_mnf.errors import InputError

JOINTS = ("alpha", "beta")


@dataclass
class Trajectories:
    """Per-joint knots of every online robot and the report of their verification.

    Attributes
    ----------
    robot_ids : ndarray of int, shape (N,)
        Ids of the robots the knots belong to (online robots only).
    knots : list of [alpha, beta]
        Per robot, arrays (n, 2) of ``(time_s, angle_rad)``.
    report : dict
        JSON-ready verification and timing report (see ``docs/trajectories.md``).
    """

    robot_ids: np.ndarray
    knots: list
    report: dict = field(default_factory=dict)

    def to_json_dict(self) -> dict:
        """``{robot_id: {"alpha": [[deg, s], ...], "beta": [[deg, s], ...]}}``."""
        return {
            str(int(rid)): {
                name: [[float(np.degrees(a)), float(t)] for t, a in np.asarray(k)]
                for name, k in zip(JOINTS, robot, strict=True)
            }
            for rid, robot in zip(self.robot_ids, self.knots, strict=True)
        }


def write_json(path: str | Path, traj: Trajectories) -> None:
    """Write the controller JSON to ``path`` (replaced atomically)."""
    try:
        write_text_atomic(path, json.dumps(traj.to_json_dict()) + "\n")
    except OSError as exc:
        raise InputError(f"cannot write: {exc}", str(path)) from None


def read_json(path: str | Path) -> tuple[np.ndarray, list]:
    """Read a controller JSON back: robot ids and knots ``(time_s, angle_rad)``.

    Raises
    ------
    InputError
        For a file that is not such a mapping.
    """
    from astrobot_mnf.validation import parse_json, read_text

    data = parse_json(read_text(path), str(path))
    if not isinstance(data, dict) or not data:
        raise InputError("expected a non-empty mapping of robot id to joints", str(path))
    ids, knots = [], []
    for rid, joints in data.items():
        try:
            ids.append(int(rid))
            rows = [np.asarray(joints[name], dtype=float) for name in JOINTS]
        except (KeyError, TypeError, ValueError):
            raise InputError(
                f"robot {rid!r}: needs alpha and beta lists of [deg, s] points", str(path)
            ) from None
        if any(r.ndim != 2 or r.shape[1] != 2 or len(r) == 0 for r in rows):
            raise InputError(f"robot {rid!r}: points must be [deg, s] pairs", str(path))
        knots.append([np.stack([r[:, 1], np.radians(r[:, 0])], axis=1) for r in rows])
    return np.asarray(ids, dtype=int), knots


def write_trajectories(group, traj: Trajectories) -> None:
    """Write ``traj`` into an open ``h5py`` group (layout in the module docstring)."""
    group.create_dataset("robot_ids", data=np.asarray(traj.robot_ids, dtype=np.int64))
    for j, name in enumerate(JOINTS):
        rows = [np.asarray(robot[j], dtype=float) for robot in traj.knots]
        offsets = np.r_[0, np.cumsum([len(r) for r in rows])].astype(np.int64)
        pts = np.concatenate(rows) if rows else np.zeros((0, 2))
        d = group.create_dataset(
            f"{name}_points", data=np.stack([np.degrees(pts[:, 1]), pts[:, 0]], 1)
        )
        d.attrs["columns"] = "angle_deg,time_s"
        group.create_dataset(f"{name}_offsets", data=offsets)
    group.attrs["report_json"] = json.dumps(traj.report)


def read_trajectories(group) -> Trajectories:
    """Read a group written by :func:`write_trajectories`."""
    ids = np.asarray(group["robot_ids"])
    per_joint = []
    for name in JOINTS:
        pts, off = np.asarray(group[f"{name}_points"]), np.asarray(group[f"{name}_offsets"])
        per_joint.append(
            [
                np.stack([pts[a:b, 1], np.radians(pts[a:b, 0])], 1)
                for a, b in zip(off[:-1], off[1:], strict=True)
            ]
        )
    knots = [list(pair) for pair in zip(*per_joint, strict=True)]
    return Trajectories(ids, knots, json.loads(group.attrs.get("report_json", "{}")))
