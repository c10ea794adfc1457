"""The HDF5 batch file: schema, the single writer, validation on open, ``load_batch``.

Layout of a batch file (format ``astrobot-mnf-batch``, version 2; see
``docs/formats.md``)::

    /                 attrs: format, format_version, package_version, created,
                             command_line, spec_json, identity_json, layout_json,
                             units_json, n_jobs, sweep_names
    /fields/000042    one group per finished field (name = job number, 6 digits)
        attrs: job, field, combo, seed, targets, params_json, summary_json,
               finished (written last)
        the datasets of store/hdf5.py, the same names as a result file:
        robot_ids (N,) int64, has_target (N,) bool, target_angles (N, 2) float64 deg,
        reached (N,) bool, convergence_step (N,) int64 (-1: never),
        failure (N,) str, blocking (N, K) int64 (-1 padded),
        paths (T+1, N, 2) float32 deg, gzip   [only with --keep-paths]
    /summary          one row per finished field, compound dtype (SUMMARY_COLUMNS
                      plus param_<name> per swept setting), in completion order

An assignment batch (root attribute ``kind = "assignment"``; a file without the
attribute is a field batch) has the columns ``ASSIGNMENT_COLUMNS`` instead, and its
field groups hold the planned field's datasets plus ``catalog_index`` and
``idle_reason`` (see ``astrobot_mnf/assignment/batch_job.py``).

Crash safety: only this module's :class:`BatchWriter` writes, from one process. A
field's datasets are written first, then its summary row, then its ``finished``
attribute, then the file is flushed; a group without ``finished`` is incomplete and
is dropped when the file is next opened for writing, and the summary table can be
rebuilt from the finished groups' ``summary_json``. The file uses the default
(oldest) HDF5 format on purpose: the ``libver='latest'`` superblock records "open
for writing" and a killed writer would leave a file HDF5 refuses to open.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from dataclasses import dataclass

import h5py
import numpy as np

from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_check import (
    FORMAT,
    FORMAT_VERSION,
    check_file,
    check_group,
    group_attrs,
)
from astrobot_mnf.store.hdf5 import STR, read_field, write_field
from astrobot_mnf.store.hdf5 import UNITS as FIELD_UNITS
from astrobot_mnf.version import package_version

#: Fixed summary columns and their dtypes (swept settings add ``param_<name>``); the
#: scalar columns are ``FieldOutcome.summary()`` keys (``outcome.SCALARS``).
SUMMARY_COLUMNS = (
    ("job", "i8"),
    ("field", "i8"),
    ("combo", "i8"),
    ("seed", "i8"),
    ("targets_file", "str"),
    ("robots", "i8"),
    ("targets", "i8"),
    ("reached", "i8"),
    ("n_failed", "i8"),
    ("n_deadlock", "i8"),
    ("n_displaced", "i8"),
    ("n_unreachable", "i8"),
    ("local_solved", "i8"),
    ("local_wall_s", "f8"),
    ("completeness", "f8"),
    ("steps", "i8"),
    ("motion_time_s", "f8"),
    ("wall_s", "f8"),
    ("collisions", "i8"),
    ("min_clearance", "f8"),
)
UNITS = {**FIELD_UNITS, "motion_time_s": "s", "wall_s": "s", "local_wall_s": "s"}
UNITS["min_clearance"] = "mm"
_STR = STR


def _np_dtype(kind):
    return _STR if kind == "str" else np.dtype(kind)


def param_kind(values) -> str:
    """Column dtype of a swept setting with these values (None stored as NaN)."""
    vals = [v for v in values if v is not None]
    if all(isinstance(v, bool) for v in vals):
        return "?" if len(vals) == len(values) else "f8"
    if all(isinstance(v, int) for v in vals) and len(vals) == len(values):
        return "i8"
    if all(isinstance(v, int | float) for v in vals):
        return "f8"
    return "str"


def summary_dtype(sweep, columns=SUMMARY_COLUMNS) -> np.dtype:
    """The compound dtype of the summary table: a kind's fixed ``columns`` (name, dtype)
    and one ``param_<name>`` column per swept setting of ``sweep`` ``[(name, values)]``."""
    cols = list(columns) + [(f"param_{n}", param_kind(list(v))) for n, v in sweep]
    return np.dtype([(n, _np_dtype(k)) for n, k in cols])


@dataclass
class FieldRecord:
    """A finished field as it travels from a worker to the writer.

    Attributes
    ----------
    job, field, combo, seed : int
        Identity of the field (see :class:`~astrobot_mnf.batch.jobs.FieldJob`).
    targets : str
        Targets file, '' for a random field.
    params : dict
        Swept settings of this field.
    arrays : dict of str to numpy.ndarray
        ``robot_ids``, ``has_target``, ``target_angles``, ``reached``,
        ``convergence_step``, ``failure``, ``blocking`` and optionally ``paths``.
    summary : dict
        The summary row (JSON-ready scalars).
    """

    job: int
    field: int
    combo: int
    seed: int
    targets: str
    params: dict
    arrays: dict
    summary: dict


def _utcnow() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _open(path, mode):
    try:
        return h5py.File(path, mode)
    except OSError as exc:
        raise InputError(
            f"{path}: cannot open the batch file ({exc}); it may be in use by "
            "another run, or not an HDF5 file"
        ) from None


class BatchWriter:
    """The only writer of a batch file; creates it or reopens it to resume.

    Parameters
    ----------
    path : str or Path
        The batch file.
    identity : dict
        The settings a resumed run must match (``BatchSpec.identity()``).
    attrs : dict
        Root attributes for a new file (``spec_json``, ``layout_json``, ``kind``, ...).
    sweep : list of (str, list)
        Swept settings, to build the summary dtype.
    n_jobs : int
        Fields the batch holds when complete.
    columns : tuple of (str, str)
        The fixed summary columns of the batch's kind (``JobKind.columns``).

    Raises
    ------
    InputError
        The file exists but is not a batch file, or was made with other settings.
    """

    def __init__(
        self, path, identity: dict, attrs: dict, sweep, n_jobs: int, columns=SUMMARY_COLUMNS
    ):
        self.path = str(path)
        self._identity = json.dumps(identity, sort_keys=True)
        self._dtype = summary_dtype(sweep, columns)
        self.resumed = os.path.exists(self.path)
        self.done: set[int] = set()
        self.f = _open(self.path, "a" if self.resumed else "x")
        try:
            if self.resumed:
                self._check_resumable(identity)
                self._repair()
            else:
                self._create(attrs, n_jobs)
        except BaseException:
            self.f.close()
            raise

    def _create(self, attrs, n_jobs):
        a = self.f.attrs
        a["format"] = FORMAT
        a["format_version"] = FORMAT_VERSION
        a["package_version"] = package_version()
        a["created"] = _utcnow()
        a["identity_json"] = self._identity
        a["units_json"] = json.dumps(UNITS)
        a["n_jobs"] = n_jobs
        for k, v in attrs.items():
            a[k] = v
        self.f.create_group("fields")
        self.f.create_dataset(
            "summary", shape=(0,), maxshape=(None,), dtype=self._dtype, chunks=(256,)
        )
        self.f.flush()

    def _check_resumable(self, identity):
        if self.f.attrs.get("format") != FORMAT:
            raise InputError(
                f"{self.path}: exists and is not an astrobot-mnf batch file; choose another --out"
            )
        old = check_file(self.f, self.path)["identity"]
        if self.f["summary"].dtype.names != self._dtype.names:
            raise InputError(f"{self.path}: summary: its columns are not this batch's")
        if old != json.loads(self._identity):
            diff = sorted(k for k in set(old) | set(identity) if old.get(k) != identity.get(k))
            raise InputError(
                f"{self.path}: made with a different configuration "
                f"(differs in: {', '.join(diff)}); refusing to resume — "
                "choose another --out or delete the file"
            )

    def _repair(self):
        """Drop incomplete field groups; rebuild the summary if it disagrees."""
        fields = self.f["fields"]
        done = {}
        for name in list(fields):
            g = fields[name]
            if g.attrs.get("finished", False):
                job, attrs = group_attrs(g, self.path)
                done[job] = attrs["summary"]
            else:
                del fields[name]
        table = self.f["summary"][:]
        jobs = list(table["job"]) if len(table) else []
        if sorted(jobs) != sorted(done) or len(set(jobs)) != len(jobs):
            rows = [done[j] for j in sorted(done)]
            self.f["summary"].resize((len(rows),))
            if rows:
                self.f["summary"][:] = self._rows(rows)
        self.f.attrs["n_finished"] = len(done)
        self.f.flush()
        self.done = set(done)

    @property
    def finished(self) -> set[int]:
        """Job numbers of the fields already in the file."""
        return self.done

    def _rows(self, rows) -> np.ndarray:
        out = np.zeros(len(rows), dtype=self._dtype)
        for i, r in enumerate(rows):
            for name in self._dtype.names:
                v = r.get(name)
                if v is None:
                    v = np.nan if self._dtype[name].kind == "f" else ""
                out[name][i] = v
        return out

    def write(self, rec: FieldRecord) -> None:
        """Append one finished field, then flush (see the module notes on ordering)."""
        name = f"{rec.job:06d}"
        fields = self.f["fields"]
        if name in fields:  # an unfinished leftover of this same job
            del fields[name]
        g = fields.create_group(name)
        write_field(g, rec.arrays)
        row = dict(rec.summary)
        g.attrs.update(
            {
                "job": rec.job,
                "field": rec.field,
                "combo": rec.combo,
                "seed": rec.seed,
                "targets": rec.targets,
                "params_json": json.dumps(rec.params),
                "summary_json": json.dumps(row),
            }
        )
        table = self.f["summary"]
        n = table.shape[0]
        table.resize((n + 1,))
        table[n] = self._rows([row])[0]
        g.attrs["finished"] = True  # last: marks the group complete
        self.finished.add(rec.job)
        self.f.attrs["n_finished"] = len(self.finished)
        self.f.flush()

    def close(self) -> None:
        """Flush and close the file."""
        if self.f.id.valid:
            self.f.flush()
            self.f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class SummaryTable(dict[str, np.ndarray]):
    """A batch's summary columns: name -> numpy array, one entry per finished field.

    Called, it returns itself: ``batch.summary()`` is the spelling of
    ``FieldOutcome.summary()``. Indexed directly (``batch.summary["job"]``), it is the
    older attribute spelling, kept because the documentation and the reports use it.
    """

    def __call__(self) -> SummaryTable:
        return self


@dataclass
class Batch:
    """A batch file read into memory (see :func:`load_batch`).

    Attributes
    ----------
    path : str
        The file.
    attrs : dict
        Root attributes (``spec``, ``layout`` and ``identity`` decoded from JSON).
    summary : SummaryTable
        ``batch.summary()``: the summary columns (dict of str to numpy.ndarray), one
        entry per finished field, sorted by job; ``pandas.DataFrame(batch.summary())``
        gives a table. ``batch.summary["job"]`` (no call) reads the same columns.
    sweep_names : list of str
        Swept settings; their columns are ``param_<name>``.
    """

    path: str
    attrs: dict
    summary: SummaryTable
    sweep_names: list

    def __post_init__(self):
        if not isinstance(self.summary, SummaryTable):
            self.summary = SummaryTable(self.summary)

    @property
    def kind(self) -> str:
        """``"field"`` or ``"assignment"`` (files without the attribute are field batches)."""
        return str(self.attrs.get("kind", "field"))

    def field(self, job: int) -> dict:
        """Arrays and attributes of one field (``paths`` when stored), checked first
        (:func:`check_group`)."""
        with _open(self.path, "r") as f:
            return read_field(check_group(f, job, self.path))

    def failures(self) -> dict:
        """Count of each failure reason over all finished fields (robots with a target)."""
        counts: dict = {}
        with _open(self.path, "r") as f:
            for job in self.summary["job"]:
                g = check_group(f, int(job), self.path)
                if "failure" not in g:  # an assignment job that was not planned
                    continue
                fail = g["failure"].asstr()[()]
                for reason, n in zip(*np.unique(fail[fail != ""], return_counts=True), strict=True):
                    counts[str(reason)] = counts.get(str(reason), 0) + int(n)
        return dict(sorted(counts.items(), key=lambda kv: -kv[1]))


def load_batch(path) -> Batch:
    """Read a batch file's attributes and summary table (finished fields only).

    Parameters
    ----------
    path : str or Path
        A file written by ``astrobot-mnf batch``.

    Returns
    -------
    Batch
        Summary columns as numpy arrays sorted by job, plus decoded attributes.

    Raises
    ------
    InputError
        Missing, unreadable, not a batch file, of another format version, or not as
        the format says (:func:`check_file`).
    """
    f = _open(path, "r")
    with f:
        a = check_file(f, str(path))
        done = {
            group_attrs(g, str(path))[0]
            for g in f["fields"].values()
            if isinstance(g, h5py.Group) and g.attrs.get("finished", False)
        }
        table = f["summary"][:]
    keep, seen = [], set()
    for i, j in enumerate(table["job"] if len(table) else []):
        if int(j) in done and int(j) not in seen:
            seen.add(int(j))
            keep.append(i)
    table = table[keep]
    table = table[np.argsort(table["job"], kind="stable")]
    summary = SummaryTable()
    for name in table.dtype.names:
        col = table[name]
        summary[name] = (
            np.array([x.decode() if isinstance(x, bytes) else x for x in col], dtype=str)
            if col.dtype == object
            else np.asarray(col)
        )
    names = [n[len("param_") :] for n in table.dtype.names if n.startswith("param_")]
    return Batch(path=str(path), attrs=a, summary=summary, sweep_names=names)
