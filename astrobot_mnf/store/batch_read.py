"""Reading a batch file: :func:`load_batch` and the :class:`Batch` it returns.

Every read is checked against the format first (:mod:`.batch_check`); the writer is
:mod:`.batch_file`.
"""

from __future__ import annotations

from dataclasses import dataclass

import h5py
import numpy as np

from astrobot_mnf.store.batch_check import check_file, check_group, group_attrs, open_batch
from astrobot_mnf.store.hdf5 import damaged_file_errors, read_field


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
        with open_batch(self.path, "r") as f, damaged_file_errors(self.path, "batch file"):
            return read_field(check_group(f, job, self.path))

    def failures(self) -> dict:
        """Count of each failure reason over all finished fields (robots with a target)."""
        counts: dict = {}
        with open_batch(self.path, "r") as f, damaged_file_errors(self.path, "batch file"):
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
    f = open_batch(path, "r")
    with f, damaged_file_errors(path, "batch file"):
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
