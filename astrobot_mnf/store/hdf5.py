"""The one HDF5 helper: how a field's per-robot arrays and paths are written and read.

A single-run result file and every field group of a batch file hold the same
datasets under the same names (``FieldOutcome.arrays()`` plus ``paths``), written
and read by the functions here. See ``docs/formats.md``.
"""

from __future__ import annotations

import contextlib
import io
import json
from collections.abc import Iterator

import h5py
import numpy as np

from astrobot_mnf.atomic import write_bytes_atomic
from astrobot_mnf.errors import InputError

STR = h5py.string_dtype("utf-8")
#: Units attribute of the datasets that carry one.
UNITS = {
    "target_angles": "deg",
    "target_xy": "mm",
    "paths": "deg",
    "convergence_step": "steps",
    "start_step": "steps",
}


@contextlib.contextmanager
def damaged_file_errors(path, what: str) -> Iterator[None]:
    """Turn what HDF5 (or a JSON attribute) raises on a damaged file into one ``InputError``.

    An edited or corrupted file can make the HDF5 library fail anywhere while it is
    read (``OSError``, ``RuntimeError``, ``KeyError``; a JSON attribute ``ValueError``):
    the reader names the file and what HDF5 said instead of a traceback.
    """
    try:
        yield
    except InputError:
        raise
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as exc:
        raise InputError(f"damaged {what} (HDF5 cannot read it: {exc})", str(path)) from None


@contextlib.contextmanager
def new_file(path) -> Iterator[h5py.File]:
    """A new HDF5 file built in memory, written to ``path`` atomically when the block ends.

    HDF5 never touches the disk itself: the whole image is written by
    :func:`astrobot_mnf.atomic.write_bytes_atomic`, so a full disk or a quota is one
    clean ``OSError`` and ``path`` keeps its old content. (When the HDF5 library's
    own writes fail, it is left in a state in which closing the file can end the
    process with a segmentation fault.) For files of one field, whose size is that
    of their arrays; the batch file, appended field by field, reserves its space
    instead (:mod:`astrobot_mnf.store.reserve`).

    Raises
    ------
    OSError
        The file could not be written; nothing is left behind.
    """
    image = io.BytesIO()
    with h5py.File(image, "w") as f:
        yield f
    write_bytes_atomic(path, image.getbuffer())


def write_field(group: h5py.Group, arrays: dict) -> None:
    """Write a field's per-robot arrays (and ``paths``, when present) into ``group``.

    Parameters
    ----------
    group : h5py.Group
        The file root (result file) or a field group (batch file).
    arrays : dict of str to ndarray
        ``FieldOutcome.arrays()``, optionally with ``paths`` (T+1, N, 2) in degrees
        (stored as float32, gzip-compressed) and ``target_xy``.
    """
    for key, arr in arrays.items():
        if key == "paths":
            arr = np.asarray(arr, dtype=np.float32)
            d = group.create_dataset(
                key,
                data=arr,
                compression="gzip",
                compression_opts=4,
                shuffle=True,
                chunks=(min(len(arr), 256), arr.shape[1], 2) if arr.size else None,
            )
            d.attrs["axes"] = "step, robot, (alpha, beta)"
        elif key == "failure":
            d = group.create_dataset(key, data=np.asarray(arr, dtype=object), dtype=STR)
        else:
            d = group.create_dataset(key, data=np.asarray(arr))
        if key in UNITS:
            d.attrs["units"] = UNITS[key]


def read_field(group: h5py.Group) -> dict:
    """Every dataset of a field group (strings decoded) and its attributes (JSON decoded)."""
    out = {}
    for k, d in group.items():
        if isinstance(d, h5py.Dataset):
            out[k] = d.asstr()[()] if d.dtype.kind == "O" else d[()]
    for k, v in group.attrs.items():
        v = v.decode() if isinstance(v, bytes) else v
        if k.endswith("_json"):
            out[k[: -len("_json")]] = json.loads(v)
        else:
            out[k] = v
    return out
