"""Batch kinds: what one job of a batch does, and the one registry that names them.

A batch's ``kind`` (``BatchSpec.kind``, the batch file's root attribute ``kind``) is
the name of a :class:`JobKind`. The kind validates its part of the specification,
solves one job in a worker, says which summary columns its records fill and which
report section draws its file. Everything else of a batch (jobs, seeds, engines,
resume, the file) is the same for every kind, and no code outside this module
compares kind names: it asks the kind object.

The batch engine must not import the layers above it, yet a batch file or a
specification names its kind before anything has imported the module that defines
it. :data:`PROVIDERS` is therefore the one table of where each kind lives: the
first :func:`get` of a name imports that module, which calls :func:`register`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

from astrobot_mnf.errors import InputError

#: The kind of a batch file without a ``kind`` attribute (written before kinds existed).
DEFAULT = "field"
#: Where each kind is defined: importing the module registers the kind.
PROVIDERS = {
    "field": "astrobot_mnf.batch.field_job",
    "assignment": "astrobot_mnf.assignment.batch_job",
    "transition": "astrobot_mnf.batch.transition_job",
    "trajectory": "astrobot_mnf.batch.trajectory_job",
}


@dataclass(frozen=True)
class JobKind:
    """What a kind of batch job does.

    Attributes
    ----------
    name : str
        The kind's name, as stored in specifications and batch files.
    check : callable
        ``check(spec)``: validate the kind's part of a
        :class:`~astrobot_mnf.batch.jobs.BatchSpec`; raises ``InputError``.
    solve : callable
        ``solve(model, spec, job, config) -> FieldRecord``: solve one job in a
        worker, given the batch's ``CollisionModel``, its specification (layout left
        out), the :class:`~astrobot_mnf.batch.jobs.FieldJob` and the job's seeded
        ``RunConfig``. A module-level function: the Dask engine pickles it.
    columns : tuple of (str, str)
        The fixed summary columns its records fill (name, dtype), in file order;
        swept settings add ``param_<name>``.
    report : str
        The module that draws the kind's report section; it provides
        ``draw(batch, batch_path, outdir) -> dict`` (writes the figures and pages,
        returns the ``report.json`` dictionary) and ``headline(report, outdir) -> str``
        (the line ``astrobot-mnf report`` prints). Imported only when a report is drawn.
    sweeps_config : bool
        Whether the swept settings are ``RunConfig`` settings of the planner (the
        assignment kind sweeps its own: catalog density and method).
    in_identity : bool
        Whether the resume identity names the kind and its ``assign`` settings
        (field batches keep the identity they had before kinds existed).
    """

    name: str
    check: Callable
    solve: Callable
    columns: tuple
    report: str
    sweeps_config: bool = True
    in_identity: bool = True

    def run_params(self, params: dict) -> dict:
        """The swept values of a combination that are ``RunConfig`` settings."""
        return dict(params) if self.sweeps_config else {}

    def identity(self, spec) -> dict:
        """The entries this kind adds to ``spec.identity()``."""
        out = {"kind": self.name, "assign": spec.assign} if self.in_identity else {}
        if getattr(spec, "export", None):  # only an exporting kind: older identities unchanged
            out["export"] = spec.export
        return out

    def report_section(self):
        """The module drawing this kind's report (see :attr:`report`)."""
        return importlib.import_module(self.report)


_REGISTRY: dict[str, JobKind] = {}


def register(kind: JobKind) -> JobKind:
    """Make ``kind`` known under ``kind.name``; returns it.

    Raises
    ------
    ValueError
        Another kind of that name is registered already.
    """
    old = _REGISTRY.setdefault(kind.name, kind)
    if old != kind:
        raise ValueError(f"batch kind {kind.name!r} is registered already")
    return kind


def names() -> list[str]:
    """Every kind's name: those of :data:`PROVIDERS`, then any registered besides."""
    return [*PROVIDERS, *(n for n in _REGISTRY if n not in PROVIDERS)]


def get(name, source: str | None = None) -> JobKind:
    """The kind called ``name``, its module imported on first use.

    Parameters
    ----------
    name : str
        A kind name (from a specification or a batch file).
    source : str, optional
        Where the name came from (a file), prefixed to the error.

    Raises
    ------
    InputError
        No kind has that name.
    """
    key = name if isinstance(name, str) else None
    if key not in _REGISTRY and key in PROVIDERS:
        importlib.import_module(PROVIDERS[key])
    if key not in _REGISTRY:
        raise InputError(f"kind: expected {' or '.join(names())}, got {name!r}", source)
    return _REGISTRY[key]
