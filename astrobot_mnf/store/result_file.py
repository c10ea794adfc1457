"""The HDF5 file of one planned field (``astrobot-mnf run --out RESULT.h5``).

Self-describing: root attributes carry the format, versions, units, the command
line and the full configuration and layout as JSON. See ``docs/formats.md``.
The file is built in memory and written atomically (:func:`astrobot_mnf.store.hdf5.new_file`),
so neither a crash nor a full disk leaves a half-written result behind.
"""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

import h5py
import numpy as np

from astrobot_mnf import kinematics as kin
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import Layout, layout_to_dict
from astrobot_mnf.store.batch_check import check_datasets
from astrobot_mnf.store.hdf5 import damaged_file_errors, new_file, read_field, write_field
from astrobot_mnf.version import package_version

FORMAT = "astrobot-mnf-result"
VERSION = 2


#: What each motion in a result file is (the file attribute ``motion_json``).
MOTION = {
    "paths": "raw plan: the planner's dense path, one sample per dt_s",
    "trajectories": "executed motion: the exported per-joint points, verified as executed",
}


def write_result(
    path: str | Path, layout: Layout, config, result, command: str = "", trajectories=None
) -> None:
    """Write a :class:`~astrobot_mnf.coordination.FieldOutcome` to HDF5.

    Parameters
    ----------
    path : str or Path
        Output file (replaced atomically).
    layout : Layout
        The layout planned on.
    config : RunConfig
        The run's configuration.
    result : FieldOutcome
        The planned field.
    command : str
        The command line, for provenance.
    trajectories : Trajectories, optional
        Exported trajectories (``astrobot_mnf.trajectories``), stored in the group
        ``trajectories`` (see ``docs/trajectories.md``).
    """
    summary = result.summary()
    try:
        with new_file(path) as f:
            a = f.attrs
            a["format"], a["format_version"], a["package_version"] = (
                FORMAT,
                VERSION,
                package_version(),
            )
            a["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
            a["command"] = command
            a["units_json"] = json.dumps({"angle": "deg", "length": "mm", "time": "s"})
            a["config_json"] = json.dumps(config.to_dict())
            a["layout_json"] = json.dumps(layout_to_dict(layout))
            a["summary_json"] = json.dumps(summary)
            a["verification_json"] = json.dumps(result.verification)
            a["dt_s"] = result.dt
            a["motion_json"] = json.dumps(MOTION)
            arrays = result.arrays()
            xy = kin.fiber(layout.arrays, result.target_angles)
            arrays["target_xy"] = np.where(result.has_target[:, None], xy, np.nan)
            arrays["paths"] = np.degrees(result.paths)
            write_field(f, arrays)
            if trajectories is not None:
                from astrobot_mnf.trajectories import write_trajectories

                write_trajectories(f.create_group("trajectories"), trajectories)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", str(path)) from None


def read_result(path: str | Path) -> dict:
    """Read a result file back into a dictionary of numpy arrays and decoded attributes."""
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise InputError(f"cannot open as HDF5 ({exc})", str(path)) from None
    with f:
        with damaged_file_errors(path, "result file"):
            if f.attrs.get("format") != FORMAT:
                raise InputError(f"not an {FORMAT} file", str(path))
            check_datasets(f, str(path), groups=("trajectories",))
            return read_field(f)


def read_outcome(path: str | Path):
    """Read a result file back as the :class:`~astrobot_mnf.coordination.FieldOutcome`
    that was written (``astrobot_mnf.load_result``).

    The per-robot arrays, ``dt``, the verification, the summary's scalars (``method``,
    ``wall_s``, ``collisions``, ``strategy``, rejected targets), the layout and the
    configuration come back as written. Files store angles in degrees and ``paths`` as
    float32, so ``paths`` and ``target_angles`` equal the planned radians to float32
    precision (about 1e-7 rad), not bit for bit. The potentials and the clock are not
    stored (``None``); the exported trajectories (the ``trajectories`` group) come back
    as ``executed``, ``paths`` being the raw plan.

    Parameters
    ----------
    path : str or Path
        A file written by ``astrobot-mnf run --out`` or ``astrobot_mnf.save``.

    Returns
    -------
    FieldOutcome

    Raises
    ------
    InputError
        Missing, unreadable or not a result file, or one without the paths.
    """
    from astrobot_mnf.coordination.config import RunConfig
    from astrobot_mnf.coordination.outcome import FieldOutcome
    from astrobot_mnf.layout import layout_from_dict

    d = read_result(path)
    missing = [k for k in ("paths", "robot_ids", "summary", "dt_s") if k not in d]
    if missing:
        raise InputError(f"not a complete result file (no {', '.join(missing)})", str(path))
    summary = d["summary"]
    if not isinstance(summary, dict):
        raise InputError(
            f"damaged result file (summary_json is a {type(summary).__name__})", str(path)
        )
    return FieldOutcome(
        robot_ids=np.asarray(d["robot_ids"]),
        has_target=np.asarray(d["has_target"], dtype=bool),
        target_angles=np.radians(np.asarray(d["target_angles"], dtype=float)),
        reached=np.asarray(d["reached"], dtype=bool),
        convergence_step=np.asarray(d["convergence_step"]),
        failure=np.asarray(d["failure"], dtype=str),
        blocking=np.asarray(d["blocking"]),
        paths=np.radians(np.asarray(d["paths"], dtype=float)),
        dt=float(d["dt_s"]),
        wall_s=float(summary.get("wall_s", 0.0)),
        collisions=int(summary.get("collisions", 0)),
        method=str(summary.get("method", "")),
        verification=d.get("verification", {}),
        strategy=summary.get("strategy", {}),
        rejected=summary.get("rejected_targets", []),
        layout=layout_from_dict(d["layout"]) if "layout" in d else None,
        config=RunConfig.from_dict(d["config"]) if "config" in d else None,
        executed=_executed(path),
    )


def _executed(path: str | Path):
    """The file's executed motion (its ``trajectories`` group), None without one."""
    from astrobot_mnf.trajectories import read_trajectories

    with h5py.File(path, "r") as f:
        return read_trajectories(f["trajectories"]) if "trajectories" in f else None
