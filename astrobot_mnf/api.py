"""The public Python API, re-exported at the top level (``import astrobot_mnf as am``).

>>> import astrobot_mnf as am
>>> layout = am.load_layout("demo-19")            # a path or a bundled name
>>> targets = am.random_targets(layout, seed=3)   # or am.load_targets("field.csv")
>>> result = am.plan(layout, targets)             # am.RunConfig(...) optional
>>> result.completeness, result.summary()["collisions"]
(1.0, 0)
"""

from __future__ import annotations

from pathlib import Path

from astrobot_mnf.errors import InputError


def load_layout(spec: str | Path | None = None):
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


def load_targets(path: str | Path):
    """A targets file (JSON or CSV; see ``docs/formats.md``) as a ``Targets`` object."""
    from astrobot_mnf.targets import load_targets as _load

    return _load(path)


def collision_model(layout, buffer_mm: float = 0.0):
    """The :class:`~astrobot_mnf.collision.CollisionModel` of ``layout`` (cached).

    Building a model computes the neighbour lists once; the package's one model
    cache (:mod:`astrobot_mnf.collision.cache`) holds the four most recently used
    models, so calling the API functions repeatedly on one layout pays for it once.
    """
    from astrobot_mnf.collision.cache import collision_model as _cached

    return _cached(layout, buffer_mm)


def random_targets(layout, seed: int = 0, fraction: float = 1.0, buffer_mm: float = 0.0):
    """A random collision-free field: one reachable target per online robot.

    Parameters
    ----------
    layout : Layout
    seed : int
        The field seed; ``plan`` of these targets with ``RunConfig(seed=seed)`` is the
        field that ``astrobot-mnf run LAYOUT --seed SEED`` plans.
    fraction : float
        Fraction of online robots that get a target, in (0, 1].
    buffer_mm : float
        Extra collision buffer the targets must clear.

    Returns
    -------
    Targets
    """
    from astrobot_mnf.targets import random_targets as _random

    return _random(collision_model(layout, buffer_mm), seed, fraction)


def plan(layout, targets=None, config=None, start_targets=None):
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

    Returns
    -------
    FieldOutcome
        ``result.completeness``, ``result.summary()``; :func:`save` and :func:`plot`
        write its result file and figure.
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
    if start_targets is not None:
        return plan_transition(model, assign_targets(model, start_targets), goal, config)
    return plan_field(model, goal, config)


def save(result, path, command: str = "") -> None:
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

    write_result(path, result.planned_layout(), result.config or RunConfig(), result, command)


def plot(result, path, title: str = "") -> None:
    """Draw layout, targets, fiber paths and failed robots to an image (PNG, SVG, PDF)."""
    from astrobot_mnf.viz.field import field_figure

    field_figure(result.planned_layout(), result, path, title)


def verify(result, layout=None, buffer_mm: float | None = None):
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
    layout,
    out: str | Path,
    fields: int,
    seed: int = 0,
    config=None,
    sweep: dict | None = None,
    workers: int | None = None,
    keep_paths: bool = False,
    quiet: bool = True,
):
    """Plan ``fields`` random fields (times every sweep combination) into a batch file.

    Parameters
    ----------
    layout : Layout
    out : str or Path
        The batch HDF5 file; resumed when it exists with the same settings.
    fields : int
        Fields per parameter combination.
    seed : int
        Batch seed; field ``i``'s seed is ``batch.field_seed(seed, i)``.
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

    Returns
    -------
    BatchOutcome
    """
    from astrobot_mnf.batch import BatchSpec
    from astrobot_mnf.batch import run_batch as _run
    from astrobot_mnf.coordination import RunConfig
    from astrobot_mnf.layout import layout_to_dict

    spec = BatchSpec(
        layout=layout_to_dict(layout),
        fields=fields,
        seed=seed,
        config=(config or RunConfig()).to_dict(),
        sweep=tuple((k, tuple(v)) for k, v in (sweep or {}).items()),
        keep_paths=keep_paths,
    )
    return _run(spec, out, workers=workers, quiet=quiet)


def load_batch(path: str | Path):
    """Read a batch file's attributes and summary table (see ``docs/batch.md``)."""
    from astrobot_mnf.store.batch_file import load_batch as _load

    return _load(path)
