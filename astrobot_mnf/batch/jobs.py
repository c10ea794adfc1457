"""What a batch runs: the specification, sweeps, per-field jobs and their seeds.

A batch is ``fields`` field seeds (or target files) times the cartesian product of
the swept parameter values. Every parameter combination runs on the *same* field
seeds, so completeness versus a parameter is a paired comparison.

Field seeds are derived from the batch seed ``S`` and the field number ``i`` as
``numpy.random.SeedSequence([S, i]).generate_state(1)[0]`` (a 32-bit integer): they
are independent of the engine, of the worker count and of completion order.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

from astrobot_mnf.batch import kinds
from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.errors import InputError
from astrobot_mnf.seeds import FIELD_RULE, field_seed

#: Target files a ``--targets-dir`` contributes, in sorted name order.
TARGET_SUFFIXES = (".json", ".csv")
#: Where the field solver lives; tests substitute a fast stand-in.
DEFAULT_SOLVER = "astrobot_mnf.coordination"


@dataclass(frozen=True)
class FieldJob:
    """One field to plan: which field, which parameters, which seed or targets file.

    Attributes
    ----------
    job : int
        Position in the batch, ``combo * n_fields + field``; the HDF5 group name.
    field : int
        Field number within its parameter combination.
    combo : int
        Index of the parameter combination (0 when nothing is swept).
    seed : int
        Field seed (see :func:`field_seed`).
    params : dict
        The swept settings of this combination.
    targets : str or None
        Targets file, or ``None`` for random targets from ``seed``.
    """

    job: int
    field: int
    combo: int
    seed: int
    params: dict
    targets: str | None = None


@dataclass(frozen=True)
class BatchSpec:
    """Everything that determines a batch's results (not how it is executed).

    Attributes
    ----------
    layout : dict
        The layout as its JSON dictionary (``layout_to_dict``).
    fields : int
        Fields per parameter combination.
    seed : int
        Batch seed.
    config : dict
        Base :class:`RunConfig` as a dictionary.
    sweep : tuple of (str, tuple)
        Swept settings and their values, in command-line order.
    targets : tuple of str
        Target files (empty for random fields).
    keep_paths : bool
        Store every field's joint paths.
    solver : str
        Module providing ``run_random_field`` and ``plan_field``.
    kind : str
        The name of the batch's :class:`~astrobot_mnf.batch.kinds.JobKind` (what one
        job does): ``"field"`` plans a field; ``"assignment"`` assigns and plans a
        random catalog, sweeping ``density`` and ``method`` (see
        :mod:`astrobot_mnf.assignment.batch_job`).
    assign : dict
        Assignment settings besides the method (``AssignConfig`` fields), for
        assignment batches.
    export : dict
        Trajectory export settings of a ``"trajectory"`` batch (``tolerance_deg``,
        ``shorten``, ``accel_deg_s2``; :mod:`astrobot_mnf.batch.trajectory_job`).
    """

    layout: dict
    fields: int
    seed: int = 0
    config: dict = field(default_factory=lambda: RunConfig().to_dict())
    sweep: tuple = ()
    targets: tuple = ()
    keep_paths: bool = False
    solver: str = DEFAULT_SOLVER
    kind: str = kinds.DEFAULT
    assign: dict = field(default_factory=dict)
    export: dict = field(default_factory=dict)

    def __post_init__(self):
        if isinstance(self.fields, bool) or not isinstance(self.fields, int) or self.fields < 1:
            raise InputError(f"--fields: must be an integer >= 1, got {self.fields!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(f"--seed: must be an integer >= 0, got {self.seed!r}")
        if self.targets and self.fields > len(self.targets):
            raise InputError(
                f"--fields: {self.fields} fields asked for but only "
                f"{len(self.targets)} target files given"
            )
        RunConfig.from_dict(self.config)
        names = [n for n, _ in self.sweep]
        if len(set(names)) != len(names):
            raise InputError("--sweep: a setting is swept twice")
        self.job_kind.check(self)

    @property
    def job_kind(self) -> kinds.JobKind:
        """The :class:`~astrobot_mnf.batch.kinds.JobKind` named by :attr:`kind`."""
        return kinds.get(self.kind)

    def run_params(self, params: dict) -> dict:
        """The swept values of a combination that are ``RunConfig`` settings."""
        return self.job_kind.run_params(params)

    @property
    def sweep_names(self) -> list[str]:
        """Swept setting names, in order."""
        return [n for n, _ in self.sweep]

    def combos(self) -> list[dict]:
        """Every parameter combination (cartesian product), first name slowest."""
        values = [vals for _, vals in self.sweep]
        return [dict(zip(self.sweep_names, c, strict=True)) for c in itertools.product(*values)]

    def jobs(self) -> list[FieldJob]:
        """All field jobs of the batch, in job order."""
        out = []
        for c, params in enumerate(self.combos()):
            for i in range(self.fields):
                out.append(
                    FieldJob(
                        job=c * self.fields + i,
                        field=i,
                        combo=c,
                        seed=field_seed(self.seed, i),
                        params=params,
                        targets=self.targets[i] if self.targets else None,
                    )
                )
        return out

    def identity(self) -> dict:
        """JSON-ready dictionary of the settings a resumed run must match."""
        return {
            **self.job_kind.identity(self),
            "field_streams": FIELD_RULE,
            "layout_sha256": hashlib.sha256(_canon(self.layout).encode()).hexdigest(),
            "fields": self.fields,
            "seed": self.seed,
            "config": self.config,
            "sweep": [[n, list(v)] for n, v in self.sweep],
            "targets": [_file_digest(p) for p in self.targets],
            "keep_paths": self.keep_paths,
        }

    def to_dict(self) -> dict:
        """JSON-ready dictionary of the whole specification (layout excluded)."""
        return {
            "fields": self.fields,
            "seed": self.seed,
            "config": self.config,
            "sweep": [[n, list(v)] for n, v in self.sweep],
            "targets": list(self.targets),
            "keep_paths": self.keep_paths,
            "solver": self.solver,
            "kind": self.kind,
            "assign": self.assign,
            **({"export": self.export} if self.export else {}),
            "seed_rule": "numpy.random.SeedSequence([seed, field]).generate_state(1)[0]",
            "field_streams": FIELD_RULE,
        }


def _canon(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def _file_digest(path: str) -> list:
    data = Path(path).read_bytes()
    return [Path(path).name, hashlib.sha256(data).hexdigest()]


def target_files(directory: str | Path) -> list[str]:
    """Target files of a ``--targets-dir``, sorted by name.

    Raises
    ------
    InputError
        The directory does not exist or holds no ``.json``/``.csv`` file.
    """
    d = Path(directory)
    if not d.is_dir():
        raise InputError(f"--targets-dir: {directory}: not a directory")
    files = sorted(
        str(p) for p in d.iterdir() if p.is_file() and p.suffix.lower() in TARGET_SUFFIXES
    )
    if not files:
        raise InputError(f"--targets-dir: {directory}: no .json or .csv target files")
    return files
