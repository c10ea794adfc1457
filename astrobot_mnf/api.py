"""The public Python API, re-exported at the top level (``import astrobot_mnf as am``).

>>> import astrobot_mnf as am
>>> layout = am.load_layout("demo-19")            # a path or a bundled name
>>> targets = am.random_targets(layout, seed=3)   # or am.load_targets("field.csv")
>>> result = am.plan(layout, targets)             # am.RunConfig(...) optional
>>> result.completeness, result.summary()["collisions"]
(1.0, 0)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from astrobot_mnf.errors import InputError
from astrobot_mnf.seeds import SeedLike, as_seed

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from astrobot_mnf.batch.runner import BatchOutcome
    from astrobot_mnf.collision.model import CollisionModel
    from astrobot_mnf.collision.verify import VerifyReport
    from astrobot_mnf.coordination.config import RunConfig
    from astrobot_mnf.coordination.outcome import FieldOutcome
    from astrobot_mnf.layout.model import Layout
    from astrobot_mnf.store.batch_read import Batch
    from astrobot_mnf.targets.io import Targets


def load_layout(spec: str | Path | None = None) -> Layout:
    """A layout from a JSON file or a bundled name.

    Parameters
    ----------
    spec : str or Path, optional
        A layout file, or the name of a bundled layout (``demo-19``,
        ``sdss-v-like``, ...); ``None`` gives the default layout (``sdss-v-like``).

    Returns
    -------
    Layout
    """
    from astrobot_mnf.layout import load_layout as _load
    from astrobot_mnf.layout.presets import resolve_layout_path

    return _load(resolve_layout_path(None if spec is None else str(spec)))


def load_targets(path: str | Path) -> Targets:
    """A targets file (JSON or CSV; see ``docs/formats.md``).

    Parameters
    ----------
    path : str or Path
        A ``.json`` or ``.csv`` targets file.

    Returns
    -------
    Targets
    """
    from astrobot_mnf.targets import load_targets as _load

    return _load(path)


def collision_model(layout: Layout, buffer_mm: float = 0.0) -> CollisionModel:
    """The :class:`~astrobot_mnf.collision.CollisionModel` of ``layout`` (cached).

    Building a model computes the neighbour lists once; the package's one model
    cache (:mod:`astrobot_mnf.collision.cache`) holds the four most recently used
    models, so calling the API functions repeatedly on one layout pays for it once.

    Parameters
    ----------
    layout : Layout
    buffer_mm : float
        Extra collision buffer (mm).

    Returns
    -------
    CollisionModel
    """
    from astrobot_mnf.collision.cache import collision_model as _cached

    return _cached(layout, buffer_mm)


def random_targets(
    layout: Layout, seed: SeedLike = 0, fraction: float = 1.0, buffer_mm: float = 0.0
) -> Targets:
    """A random collision-free field: one reachable target per online robot.

    Parameters
    ----------
    layout : Layout
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
        The field seed; ``plan`` of these targets with ``RunConfig(seed=seed)`` is the
        field that ``astrobot-mnf run LAYOUT --seed SEED`` plans. An integer is the
        field seed itself; ``None`` (fresh entropy), a ``SeedSequence`` or a
        ``Generator`` (which advances) become an integer field seed first
        (:func:`astrobot_mnf.seeds.as_seed`), kept in ``targets.seed`` so the field
        can be planned and repeated like any other.
    fraction : float
        Fraction of online robots that get a target, in (0, 1].
    buffer_mm : float
        Extra collision buffer the targets must clear.

    Returns
    -------
    Targets
    """
    from astrobot_mnf.targets import random_targets as _random

    field = as_seed(seed)
    return _random(collision_model(layout, buffer_mm), field, fraction)


def plan(
    layout: Layout,
    targets: Targets | None = None,
    config: RunConfig | None = None,
    start_targets: Targets | None = None,
    start: Targets | ArrayLike | None = None,
    trajectories: bool = False,
) -> FieldOutcome:
    """Plan collision-free moves from the fold onto ``targets`` and verify them.

    Parameters
    ----------
    layout : Layout
    targets : Targets, optional
        What to reach; default: the random field of ``config.seed``.
    config : RunConfig, optional
        Settings (``RunConfig()`` by default). When ``targets`` came from
        :func:`random_targets` and ``config`` is not given, the planner seed is the
        field seed, as on the command line.
    start_targets : Targets, optional
        Field to field: start on these targets instead of the fold (A -> fold -> B).
    start : Targets or array_like of shape (N, 2), optional
        Direct reconfiguration: start on these targets (field A) or on this
        collision-free configuration (rad) and go to ``targets`` without folding
        (``coordination.reconfigure.plan_direct``; docs/reconfiguration.md).
    trajectories : bool
        Also export the executed motion (``run --trajectories``): ``result.executed``
        (``astrobot_mnf.trajectories.Trajectories``: points, and the report with motion
        time, lower bound and verification), while ``result.paths`` is the raw plan.

    Returns
    -------
    FieldOutcome
        ``result.completeness``, ``result.summary()``; :func:`save` and :func:`plot`
        write its result file and figure (the executed motion, when exported).
    """
    from astrobot_mnf.coordination import RunConfig, plan_field, plan_transition
    from astrobot_mnf.targets import assign_targets

    if config is None:
        config = RunConfig(seed=getattr(targets, "seed", None) or 0)
    if not isinstance(config, RunConfig):
        raise InputError(f"config: expected a RunConfig, got {type(config).__name__}")
    model = collision_model(layout, config.buffer_mm)
    if targets is None:
        targets = random_targets(layout, config.seed, buffer_mm=config.buffer_mm)
    goal = assign_targets(model, targets)
    if start is not None and start_targets is not None:
        raise InputError("start: give start or start_targets, not both")
    if start_targets is not None:
        result = plan_transition(model, assign_targets(model, start_targets), goal, config)
    elif start is not None:
        from astrobot_mnf.coordination.reconfigure import plan_direct
        from astrobot_mnf.targets import Targets

        q0 = assign_targets(model, start).angles if isinstance(start, Targets) else start
        result = plan_direct(model, q0, goal, config)
    else:
        result = plan_field(model, goal, config)
    if trajectories:
        from astrobot_mnf.trajectories import build_trajectories

        result.executed = build_trajectories(result, model)
    return result


def recover(
    result: FieldOutcome,
    stalled,
    at_time: float | None = None,
    targets: Targets | None = None,
    config: RunConfig | None = None,
) -> FieldOutcome:
    """Re-plan an executed plan from its configuration at ``at_time``, robots stalled.

    The robots ``stalled`` (ids) stop at ``at_time`` s and stand there as obstacles
    (offline at their angles); the others go on from where they are to ``targets``
    (default: the plan's own). See docs/reconfiguration.md.

    Parameters
    ----------
    result : FieldOutcome
        The executed plan (:func:`plan`'s result or :func:`load_result`).
    stalled : iterable of int
        Robot ids.
    at_time : float, optional
        Seconds into the plan's motion (default: its end).
    targets : Targets, optional
    config : RunConfig, optional
        Default: the configuration the plan was made with.

    Returns
    -------
    FieldOutcome
        Planned on the layout with the stalled robots offline (``result.layout``).
    """
    from astrobot_mnf.coordination.recovery import plan_recovery

    return plan_recovery(result, stalled, at_time, targets, config)


def save(result: FieldOutcome, path: str | Path, command: str = "") -> None:
    """Write a planned field to an HDF5 result file (the file of ``run --out``).

    Parameters
    ----------
    result : FieldOutcome
        A planned field (it knows its layout and settings).
    path : str or Path
        Output file, replaced atomically.
    command : str
        The command line, for provenance.
    """
    from astrobot_mnf.coordination import RunConfig
    from astrobot_mnf.store.result_file import write_result

    traj = result.executed
    if traj is not None and not traj.report.get("verified", False):
        traj = None  # a trajectory that fails verification is never written
    layout, config = result.planned_layout(), result.config or RunConfig()
    write_result(path, layout, config, result, command, traj)


def load_result(path: str | Path) -> FieldOutcome:
    """Read a result file (of :func:`save` or ``run --out``) back as a ``FieldOutcome``.

    The object :func:`plan` returned, with its layout and configuration: its
    ``summary()``, :func:`verify`, :func:`plot` and :func:`save` work on it. Angles
    are stored in degrees and the paths as float32, so ``paths`` and
    ``target_angles`` come back to float32 precision (about 1e-7 rad); the other
    arrays and the summary come back as written.

    Parameters
    ----------
    path : str or Path
        A result HDF5 file.

    Returns
    -------
    FieldOutcome

    Raises
    ------
    InputError
        Missing, unreadable or not a result file.
    """
    from astrobot_mnf.store.result_file import read_outcome

    return read_outcome(path)


def plot(result: FieldOutcome, path: str | Path, title: str = "") -> None:
    """Draw layout, targets, fiber paths and failed robots to an image (PNG, SVG, PDF).

    The paths drawn are the executed motion when ``result.executed`` holds it, else
    the plan.

    Parameters
    ----------
    result : FieldOutcome
        A planned field.
    path : str or Path
        The image; its suffix chooses the format.
    title : str
        Figure title.
    """
    from astrobot_mnf.trajectories import executed_outcome
    from astrobot_mnf.viz.field import field_figure

    field_figure(result.planned_layout(), executed_outcome(result, result.executed), path, title)


def verify(
    result: FieldOutcome | ArrayLike,
    layout: Layout | None = None,
    buffer_mm: float | None = None,
) -> VerifyReport:
    """Prove a planned field collision-free again, between samples included.

    Parameters
    ----------
    result : FieldOutcome or array_like
        A planned field, or a trajectory (T, N, 2) of joint angles in rad.
    layout : Layout, optional
        Needed for a bare trajectory; default ``result.layout``.
    buffer_mm : float, optional
        Collision buffer; default the one planned with (0 for a bare trajectory).

    Returns
    -------
    VerifyReport
    """
    from astrobot_mnf.collision import verify as _verify

    layout = layout if layout is not None else getattr(result, "layout", None)
    if layout is None:
        raise InputError("verify: give the layout the trajectory was planned on")
    if buffer_mm is None:
        config = getattr(result, "config", None)
        buffer_mm = config.buffer_mm if config is not None else 0.0
    paths = getattr(result, "paths", result)
    return _verify(collision_model(layout, buffer_mm), paths)


def run_batch(
    layout: Layout,
    out: str | Path,
    fields: int,
    seed: SeedLike = 0,
    config: RunConfig | None = None,
    sweep: Mapping[str, Sequence[object]] | None = None,
    workers: int | None = None,
    keep_paths: bool = False,
    quiet: bool = True,
    trajectories: bool = False,
) -> BatchOutcome:
    """Plan ``fields`` random fields (times every sweep combination) into a batch file.

    Parameters
    ----------
    layout : Layout
    out : str or Path
        The batch HDF5 file; resumed when it exists with the same settings.
    fields : int
        Fields per parameter combination.
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
        Batch seed; field ``i``'s seed is ``seeds.field_seed(seed, i)``. Other forms
        than an integer become an integer batch seed first
        (:func:`astrobot_mnf.seeds.as_seed`), which the batch file records.
    config : RunConfig, optional
        Base settings.
    sweep : dict, optional
        ``{setting: [values, ...]}``, swept as a cartesian product.
    workers : int, optional
        Processes (default: the core count; 1 plans in this process).
    keep_paths : bool
        Store every field's joint paths.
    quiet : bool
        No progress output.
    trajectories : bool
        Also export and verify every field's trajectories (``batch --trajectories``).

    Returns
    -------
    BatchOutcome
    """
    from astrobot_mnf.batch import BatchSpec
    from astrobot_mnf.batch import run_batch as _run
    from astrobot_mnf.batch.trajectory_job import KIND, export_settings
    from astrobot_mnf.coordination import RunConfig
    from astrobot_mnf.layout import layout_to_dict

    spec = BatchSpec(
        layout=layout_to_dict(layout),
        fields=fields,
        seed=as_seed(seed),
        config=(config or RunConfig()).to_dict(),
        sweep=tuple((k, tuple(v)) for k, v in (sweep or {}).items()),
        keep_paths=keep_paths,
        **({"kind": KIND.name, "export": export_settings()} if trajectories else {}),
    )
    return _run(spec, out, workers=workers, quiet=quiet)


def load_batch(path: str | Path) -> Batch:
    """Read a batch file's attributes and summary table (see ``docs/batch.md``).

    Parameters
    ----------
    path : str or Path
        A file of :func:`run_batch` or ``astrobot-mnf batch``.

    Returns
    -------
    Batch
        ``batch.summary()``: the summary columns, one entry per finished field.
    """
    from astrobot_mnf.store.batch_read import load_batch as _load

    return _load(path)
