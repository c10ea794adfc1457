"""Checks of a batch file against its format, before anything it claims is read.

A batch file may have been edited, cut short or written by another version. Every
reader (:func:`~astrobot_mnf.store.batch_read.load_batch`, the report, a resumed
run's :class:`~astrobot_mnf.store.batch_file.BatchWriter`) checks what it is about
to read here first: the format and its version (only :data:`FORMAT_VERSION` is read
or appended to), the root attributes, the sizes that the header and the datasets
declare (never allocated beyond :data:`MAX_JOBS` rows or
:data:`MAX_DATASET_BYTES`), and each field group's attributes, dtypes and shapes.
What is wrong becomes one :class:`~astrobot_mnf.errors.InputError` naming the file
and the attribute or dataset.
"""

from __future__ import annotations

import re

import h5py
import numpy as np

from astrobot_mnf.errors import InputError
from astrobot_mnf.validation import parse_json

FORMAT = "astrobot-mnf-batch"
FORMAT_VERSION = 2
#: The most jobs one batch file holds (``batch --fields`` times the combinations of
#: ``--sweep``; at tens of fields per minute that is days of planning); a file whose
#: header, summary table or fields group claims more is refused unread.
MAX_JOBS = 100_000
#: The most bytes a reader allocates for one dataset of a field group (kept paths),
#: and the most robots (rows of the per-robot datasets) of one field.
MAX_DATASET_BYTES = 2 * 2**30
MAX_ROBOTS = 1_000_000
#: Field datasets: accepted dtype kinds and shape ("n": robots, None: any length).
_DATASETS = {
    **dict.fromkeys(("robot_ids", "convergence_step", "start_step"), ("iu", ("n",))),
    **dict.fromkeys(("catalog_index",), ("iu", ("n",))),
    **dict.fromkeys(("has_target", "reached"), ("b", ("n",))),
    **dict.fromkeys(("failure", "idle_reason"), ("OS", ("n",))),
    **dict.fromkeys(("target_angles", "target_xy"), ("f", ("n", 2))),
    "blocking": ("iu", ("n", None)),
    "paths": ("f", (None, "n", 2)),
}
#: A summary column name (``param_<setting>`` names figure files of the report).
_COLUMN = re.compile(r"[A-Za-z0-9_.]+")
_ROOT_JSON = {"spec_json": True, "layout_json": True, "identity_json": True, "units_json": False}


def _integer(v) -> bool:
    return isinstance(v, int | np.integer) and not isinstance(v, bool | np.bool_)


def check_file(f: h5py.File, path: str) -> dict:
    """Check an open batch file against its format version; its root attributes with
    the ``*_json`` ones decoded (``spec``, ``layout``, ``identity``, ``units``).

    Only the header is read: the summary table's size is checked against
    :data:`MAX_JOBS` before anyone reads it.

    Raises
    ------
    InputError
        Naming the file and the attribute, group or dataset that is wrong: another
        format, a newer or older ``format_version`` (only :data:`FORMAT_VERSION` is
        read, and never appended to otherwise), a ``*_json`` attribute that is not a
        JSON object, a bad ``kind`` or ``n_jobs``, no ``fields`` group, or a
        ``summary`` that is not a table of at most :data:`MAX_JOBS` rows with a
        ``job`` column and plain column names (letters, digits, ``_`` and ``.``).
    """
    a = dict(f.attrs)
    if a.get("format") != FORMAT:
        raise InputError(f"{path}: not an astrobot-mnf batch file")
    _check_version(_plain(a.get("format_version")), path)
    for key, required in _ROOT_JSON.items():
        if key in a or required:
            a[key[: -len("_json")]] = _json_object(a.pop(key, None), key, path)
    if not isinstance(a["spec"].get("config", {}), dict):
        got = _plain(a["spec"]["config"])
        raise InputError(f"spec_json: config: expected a JSON object, got {got!r:.60}", path)
    if not isinstance(a.get("kind", "field"), str):
        raise InputError(f"kind: expected a string, got {_plain(a['kind'])!r}", path)
    n = _plain(a.get("n_jobs"))
    if not _integer(n) or not 0 <= n <= MAX_JOBS:
        raise InputError(f"n_jobs: expected an integer from 0 to {MAX_JOBS}, got {n!r}", path)
    fields = f.get("fields")
    if not isinstance(fields, h5py.Group) or len(fields) > MAX_JOBS:
        raise InputError(f"fields: expected a group of at most {MAX_JOBS} fields", path)
    _check_summary(f.get("summary"), path)
    return a


def _plain(v):
    """A numpy scalar as the Python scalar it holds (for messages and comparisons)."""
    return v.item() if isinstance(v, np.generic) else v


def _check_version(v, path: str) -> None:
    if _integer(v) and v == FORMAT_VERSION:
        return
    if _integer(v) and v > FORMAT_VERSION:
        why = "written by a newer astrobot-mnf; upgrade it to read this file"
    elif _integer(v):
        why = "an older format this astrobot-mnf no longer reads"
    else:
        why = "expected an integer"
    raise InputError(
        f"format_version: {v!r}: {why} (this astrobot-mnf reads version {FORMAT_VERSION})",
        path,
    )


def _json_object(raw, key: str, path: str) -> dict:
    doc = parse_json(raw, f"{path}: {key}") if isinstance(raw, str) else raw
    if not isinstance(doc, dict):
        raise InputError(f"{key}: expected a JSON object, got {_plain(raw)!r:.60}", path)
    return doc


def _check_summary(table, path: str) -> None:
    """The summary table's shape, size and columns, from its header only."""
    if not isinstance(table, h5py.Dataset):
        raise InputError("summary: missing (expected a table dataset)", path)
    names = table.dtype.names
    if table.ndim != 1 or names is None:
        raise InputError(
            f"summary: expected a one-dimensional table, got shape {table.shape} of {table.dtype}",
            path,
        )
    if table.shape[0] > MAX_JOBS:
        raise InputError(f"summary: {table.shape[0]} rows, more than {MAX_JOBS}", path)
    if "job" not in names or table.dtype["job"].kind not in "iu":
        raise InputError("summary: expected an integer job column", path)
    odd = [n for n in names if not _COLUMN.fullmatch(n)]
    if odd:
        raise InputError(f"summary: column name {odd[0]!r} is not letters, digits, _ and .", path)


def group_attrs(g: h5py.Group, path: str) -> tuple[int, dict]:
    """A finished field group's job number and attributes (``*_json`` decoded, objects)."""
    out = {}
    for k, v in g.attrs.items():
        if k.endswith("_json"):
            v = parse_json(v, f"{path}: {g.name}.{k}") if isinstance(v, str) else v
            if not isinstance(v, dict):
                raise InputError(f"{g.name}: {k}: expected a JSON object, got {v!r:.60}", path)
            k = k[: -len("_json")]
        out[k] = v
    job = out.get("job")
    if not _integer(job) or not 0 <= job < MAX_JOBS or g.name != f"/fields/{job:06d}":
        raise InputError(f"{g.name}: job: expected its group's job number, got {job!r}", path)
    return int(job), out


def check_group(f: h5py.File, job: int, path: str) -> h5py.Group:
    """The field group of ``job``, checked before a byte of its datasets is read.

    Raises
    ------
    InputError
        A missing group, bad attributes, a dataset of another dtype or shape than
        the format's (``n`` robots: ``robot_ids``' length, at most
        :data:`MAX_ROBOTS`), or one declaring more than :data:`MAX_DATASET_BYTES`.
    """
    g = f["fields"].get(f"{job:06d}")
    if not isinstance(g, h5py.Group):
        raise InputError(f"fields/{job:06d}: missing, though the summary lists job {job}", path)
    group_attrs(g, path)
    return check_datasets(g, path)


def check_datasets(g: h5py.Group, path: str, groups: tuple = ()) -> h5py.Group:
    """Check a field's datasets (a batch file's field group, a result file's root).

    Each must have the format's dtype kind and shape (``n`` robots: ``robot_ids``'
    length, at most :data:`MAX_ROBOTS`) and declare at most :data:`MAX_DATASET_BYTES`;
    members named in ``groups`` (a result file's ``trajectories``) are skipped.

    Raises
    ------
    InputError
        The first dataset that is not as the format says.
    """
    ids = g.get("robot_ids")
    if not isinstance(ids, h5py.Dataset) or ids.ndim != 1 or ids.shape[0] > MAX_ROBOTS:
        got = f"{ids.shape} {ids.dtype}" if isinstance(ids, h5py.Dataset) else "missing"
        raise InputError(
            f"{g.name}/robot_ids: expected one id per robot, at most {MAX_ROBOTS} ({got})", path
        )
    n = ids.shape[0]
    for name, d in g.items():
        if name in groups and isinstance(d, h5py.Group):
            continue
        kinds, shape = _DATASETS.get(name, (None, None))
        ok = isinstance(d, h5py.Dataset) and d.size * d.dtype.itemsize <= MAX_DATASET_BYTES
        if ok and kinds is not None:
            want = tuple(n if s == "n" else s for s in shape)
            ok = d.dtype.kind in kinds and len(d.shape) == len(want)
            ok = ok and all(w is None or w == s for w, s in zip(want, d.shape, strict=False))
        if not ok:
            got = f"{d.shape} {d.dtype}" if isinstance(d, h5py.Dataset) else "a group"
            raise InputError(f"{g.name}/{name}: not as the format says ({got})", path)
    return g


def check_columns(batch, columns) -> None:
    """Refuse a summary table without the fixed ``columns`` (name, dtype) of its kind.

    Parameters
    ----------
    batch : astrobot_mnf.store.batch_read.Batch
        A loaded batch.
    columns : tuple of (str, str)
        ``JobKind.columns`` of the batch's kind.

    Raises
    ------
    InputError
        A missing column or one of another dtype (a wrong or missing ``kind``).
    """
    for name, kind in columns:
        col = batch.summary.get(name)
        want = {"str": "OSU", "f8": "fiu", "?": "b"}.get(kind, "iu")
        if col is None or col.dtype.kind not in want:
            got = "missing" if col is None else f"of dtype {col.dtype}"
            raise InputError(
                f"summary: column {name!r} is {got}, not {kind} as the {batch.kind!r} kind has "
                "batch (is the file's kind attribute right?)",
                batch.path,
            )


def open_batch(path, mode: str) -> h5py.File:
    """``h5py.File(path, mode)``, a failure to open as one :class:`InputError`."""
    try:
        return h5py.File(path, mode)
    except OSError as exc:
        raise InputError(
            f"{path}: cannot open the batch file ({exc}); it may be in use by "
            "another run, or not an HDF5 file"
        ) from None
