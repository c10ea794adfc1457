"""The HDF5 batch file: schema and the single writer (the reader: :mod:`.batch_read`).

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

import numpy as np

from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_check import (
    FORMAT,
    FORMAT_VERSION,
    check_file,
    group_attrs,
    open_batch,
)
from astrobot_mnf.store.hdf5 import STR, damaged_file_errors, write_field
from astrobot_mnf.store.hdf5 import UNITS as FIELD_UNITS
from astrobot_mnf.store.reserve import OVERHEAD, SpaceReserve, field_bytes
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
        self._reserve = SpaceReserve(self.path)
        try:
            self._reserve.probe(OVERHEAD)  # a full disk: refused before HDF5 writes a byte
            self.f = open_batch(self.path, "a" if self.resumed else "x")
        except BaseException:
            self._reserve.close()
            raise
        try:
            if self.resumed:
                with damaged_file_errors(self.path, "batch file"):
                    self._check_resumable(identity)
                    self._repair()
            else:
                self._create(attrs, n_jobs)
        except BaseException:
            self.f.close()
            self._reserve.close()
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
        """Append one finished field, then flush (see the module notes on ordering).

        A full disk raises :class:`~astrobot_mnf.store.reserve.DiskFull` before any of
        the field is written (the file keeps every earlier field).
        """
        self._reserve.probe(field_bytes(rec.arrays))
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
        try:
            if self.f.id.valid:
                self.f.flush()
                self.f.close()
        finally:
            self._reserve.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
