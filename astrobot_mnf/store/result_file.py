"""The HDF5 file of one planned field (``astrobot-mnf run --out RESULT.h5``).

Self-describing: root attributes carry the format, versions, units, the command
line and the full configuration and layout as JSON. See ``docs/formats.md``.
The file is written to a temporary name and renamed, so a crash never leaves a
half-written result behind.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from pathlib import Path

import h5py
import numpy as np

from astrobot_mnf import __version__
from astrobot_mnf import kinematics as kin
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import Layout, layout_to_dict

FORMAT = "astrobot-mnf-result"
VERSION = 1


def write_result(path: str | Path, layout: Layout, config, result, command: str = "") -> None:
    """Write a :class:`~astrobot_mnf.coordination.FieldResult` to HDF5.

    Parameters
    ----------
    path : str or Path
        Output file (replaced atomically).
    layout : Layout
        The layout planned on.
    config : RunConfig
        The run's configuration.
    result : FieldResult
        The planned field.
    command : str
        The command line, for provenance.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with h5py.File(tmp, "w") as f:
            a = f.attrs
            a["format"], a["format_version"], a["package_version"] = FORMAT, VERSION, __version__
            a["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
            a["command"] = command
            a["units"] = json.dumps({"angle": "deg", "length": "mm", "time": "s"})
            a["config"] = json.dumps(config.to_dict())
            a["layout"] = json.dumps(layout_to_dict(layout))
            summary = result.to_summary()
            for key in (
                "robots",
                "targets",
                "completeness",
                "reached",
                "collisions",
                "steps",
                "motion_time_s",
                "wall_s",
            ):
                a[key] = summary[key]
            a["dt_s"] = config.dt
            a["verification"] = json.dumps(result.verification)
            a["strategy"] = json.dumps(result.strategy)
            a["rejected_targets"] = json.dumps(result.rejected)
            g = f.create_group("robots")
            g["id"] = result.robot_ids
            g["has_target"] = result.has_target
            g["reached"] = result.reached
            g["convergence_step"] = result.convergence_step
            g["failure"] = np.array(result.failure, dtype=h5py.string_dtype())
            g["blocking"] = result.blocking
            g["target_angles"] = np.degrees(result.target_angles)
            g["target_angles"].attrs["units"] = "deg"
            xy = kin.fiber(layout.arrays, result.target_angles)
            g["target_xy"] = np.where(result.has_target[:, None], xy, np.nan)
            g["target_xy"].attrs["units"] = "mm"
            d = f.create_dataset(
                "paths",
                data=np.degrees(result.paths),
                compression="gzip",
                compression_opts=4,
                shuffle=True,
                chunks=(min(len(result.paths), 256), result.paths.shape[1], 2),
            )
            d.attrs["units"] = "deg"
            d.attrs["axes"] = "step, robot, (alpha, beta)"
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise InputError(f"cannot write: {exc}", str(path)) from None


def read_result(path: str | Path) -> dict:
    """Read a result file back into a dictionary of numpy arrays and attributes."""
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != FORMAT:
            raise InputError(f"not an {FORMAT} file", str(path))
        out = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        for k, v in f["robots"].items():
            out[k] = v[()]
        out["failure"] = np.array(
            [s.decode() if isinstance(s, bytes) else s for s in out["failure"]]
        )
        out["paths"] = f["paths"][()]
    return out
