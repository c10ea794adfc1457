"""The HDF5 file of one planned field (``astrobot-mnf run --out RESULT.h5``).

Self-describing: root attributes carry the format, versions, units, the command
line and the full configuration and layout as JSON. See ``docs/formats.md``.
The file is written through :func:`astrobot_mnf.atomic.atomic_path`, so a crash
never leaves a half-written result behind.
"""

from __future__ import annotations

import datetime as _dt
import json
from pathlib import Path

import h5py
import numpy as np

from astrobot_mnf import kinematics as kin
from astrobot_mnf.atomic import atomic_path
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import Layout, layout_to_dict
from astrobot_mnf.store.hdf5 import read_field, write_field
from astrobot_mnf.version import package_version

FORMAT = "astrobot-mnf-result"
VERSION = 2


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
        with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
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
            arrays = result.arrays()
            xy = kin.fiber(layout.arrays, result.target_angles)
            arrays["target_xy"] = np.where(result.has_target[:, None], xy, np.nan)
            arrays["paths"] = np.degrees(result.paths)
            write_field(f, arrays)
            if trajectories is not None:
                from astrobot_mnf.trajectories import write_trajectories

                write_trajectories(f.create_group("trajectories"), trajectories)
    except OSError as exc:
        raise InputError(f"cannot write: {exc}", str(path)) from None


def read_result(path: str | Path) -> dict:
    """Read a result file back into a dictionary of numpy arrays and decoded attributes."""
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise InputError(f"cannot open as HDF5 ({exc})", str(path)) from None
    with f:
        if f.attrs.get("format") != FORMAT:
            raise InputError(f"not an {FORMAT} file", str(path))
        return read_field(f)
