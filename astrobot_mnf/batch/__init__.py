"""Batch runs: many fields and parameter sweeps, one resumable HDF5 file, a report.

``run_batch(spec, out)`` plans every field of a :class:`BatchSpec` on a local process
pool or Dask and appends each finished field to the batch file; ``load_batch(path)``
reads it back; ``make_report(path, outdir)`` draws the figures. See ``docs/batch.md``.
"""

from astrobot_mnf.batch.jobs import BatchSpec, FieldJob, field_seed
from astrobot_mnf.batch.runner import BatchOutcome, run_batch
from astrobot_mnf.coordination.settings import parse_assignment
from astrobot_mnf.store.batch_file import FORMAT, FORMAT_VERSION, BatchWriter
from astrobot_mnf.store.batch_read import Batch, load_batch

__all__ = [
    "BatchSpec",
    "FieldJob",
    "field_seed",
    "parse_assignment",
    "run_batch",
    "BatchOutcome",
    "Batch",
    "BatchWriter",
    "load_batch",
    "FORMAT",
    "FORMAT_VERSION",
]
