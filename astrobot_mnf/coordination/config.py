"""The validated, frozen configuration of one astrobot coordination run.

:class:`RunConfig` nests the potentials' own parameter sets
(:class:`~astrobot_mnf.potentials.MNFParams` as ``mnf``,
:class:`~astrobot_mnf.potentials.DNFParams` as ``dnf``) under their own names. On the
command line, in files and in :meth:`RunConfig.to_dict` a nested setting is written
with a dot: ``mnf.lambda2``, ``mnf.alpha``, ``dnf.sensing_radius``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields

from astrobot_mnf.errors import InputError
from astrobot_mnf.layout.parts import SPEED_RANGE_DEG_S
from astrobot_mnf.potentials.params import DNFParams, MNFParams
from astrobot_mnf.validation import integer, positive

#: Settings of each nested parameter set, by its RunConfig field name.
NESTED = {"mnf": MNFParams, "dnf": DNFParams}
#: Names files written before the nesting used (read by :meth:`RunConfig.from_dict`).
LEGACY_NAMES = {
    "lambda1": "mnf.lambda1",
    "lambda2": "mnf.lambda2",
    "lambda3": "mnf.lambda3",
    "kernel_beta": "mnf.beta",
    "confinement": "mnf.alpha",
    "dnf_k": "dnf.k",
    "dnf_sensing_mm": "dnf.sensing_radius",
}

#: Largest joint move per step (deg): below 1e-3 deg a field needs millions of steps,
#: above 10 deg the step would jump over a capsule.
STEP_RANGE_DEG = (1e-3, 10.0)
#: Cell side (deg) of the boxed-in lattice: below 0.1 deg one robot's lattice has
#: millions of cells, above 30 deg it proves nothing.
LOCAL_RESOLUTION_RANGE_DEG = (0.1, 30.0)

METHODS = ("mnf", "dnf")
DIRECTIONS = ("reverse", "forward")


@dataclass(frozen=True)
class RunConfig:
    """Settings of :func:`astrobot_mnf.coordination.plan_field`.

    Attributes
    ----------
    method : {"mnf", "dnf"}
        Potential that steers each robot in joint space.
    direction : {"reverse", "forward"}
        ``reverse``: plan targets -> fold, then play it backwards (all robots share
        one collision-free destination); ``forward``: plan fold -> targets directly.
    speed_deg_s : float
        Joint speed limit (deg/s), the same for alpha and beta; from 1e-3 to 1e4
        (:data:`SPEED_RANGE_DEG_S`).
    step_deg : float
        Largest joint move per step (deg), from 1e-3 to 10 (:data:`STEP_RANGE_DEG`);
        the time step is ``step_deg / speed_deg_s``.
    speed_alpha_deg_s, speed_beta_deg_s : float or None
        Hardware speed limit of each joint (deg/s, the range of ``speed_deg_s``);
        ``None`` is ``speed_deg_s``. The plan is made at ``speed_deg_s``; exported
        trajectories are timed and checked against these (``docs/trajectories.md``).
    accel_deg_s2 : float or None
        Joint acceleration limit of exported trajectories (deg/s^2, > 0); ``None``:
        none (``run --accel`` overrides it).
    max_steps : int
        Step limit of one descent.
    mnf : MNFParams
        The MNF's parameters: ``lambda1``, ``lambda2``, ``lambda3`` (attractive,
        repulsive, associative factors; joint-space errors in rad, clearances in
        units of ``length_scale_mm``), ``beta`` (kernel factor), ``alpha`` (the
        confinement factor, > 1; ``None`` solves alpha-dagger per robot, slow),
        ``d_floor``. Defaults: 1, 1, 0.001, 10, 2, 1e-3.
    association : str
        ``"total"``, ``"none"`` or ``"K"`` (an integer string): K uniform coalitions.
    length_scale_mm : float
        Clearances are divided by this before entering the potentials.
    dnf : DNFParams
        The DNF's parameters: ``k`` (exponent, default 2), ``sensing_radius`` (in
        mm here, default 3; the planner divides it by ``length_scale_mm``),
        ``scale``, ``d_floor``.
    beta_weight : float
        Preconditioner of the descent: the beta component of the negative gradient
        is multiplied by this (> 0). Values above 1 retract the beta arm before the
        alpha arm swings, which frees most interlocked neighbours.
    deadlock_window : int
        Steps without a new best distance to the goal that mark a robot stuck.
    perturb_steps : int
        Length (steps) of one random escape manoeuvre of a stuck robot.
    max_escapes : int
        Escape manoeuvres before a robot is declared deadlocked.
    escape_single_joint : bool
        The first two escapes move beta, then alpha, straight towards the goal;
        the others (and all when False) take a random joint direction.
    max_rounds : int
        Most re-planning rounds in the reverse direction (each failed round drops
        the robots that could not fold); when the last round still fails, every
        robot still in play waits folded and is reported as ``round-limit``.
    retries : int
        When robots deadlock, the descent is tried again with up to this many other
        settings (``coordination.field.RETRY_VARIANTS``) and the best outcome is kept.
    local_samples : int
        Effort bound of the residual-cluster planner (``local_cluster.py``): the most
        RRT-Connect samples per cluster and search level; ``0`` turns the stage off.
        It runs only when the reverse descent leaves robots failed.
    local_max_robots : int
        The largest cluster (robots) the residual-cluster planner searches: the
        failed component with its parkers, then with its closest neighbours up to
        this; a larger component stays failed.
    local_resolution_deg : float
        Cell side (deg) of the joint lattice on which a target is proven boxed in
        (``unreachable``); finer proves more, never a reachable target.
    buffer_mm : float
        Extra collision buffer added to every robot capsule (mm).
    seed : int
        Planner seed: seeds the escape manoeuvres. When a random field is planned
        (``run_random_field``, ``astrobot-mnf run --seed S``, a batch field), the
        field seed is used here too, so one number reproduces the whole field.
    """

    method: str = "mnf"
    direction: str = "reverse"
    speed_deg_s: float = 30.0
    step_deg: float = 1.0
    speed_alpha_deg_s: float | None = None
    speed_beta_deg_s: float | None = None
    accel_deg_s2: float | None = None
    max_steps: int = 1500
    mnf: MNFParams = field(
        default_factory=lambda: MNFParams(lambda1=1.0, lambda2=1.0, lambda3=0.001, alpha=2.0)
    )
    association: str = "total"
    length_scale_mm: float = 1.0
    dnf: DNFParams = field(default_factory=lambda: DNFParams(k=2.0, sensing_radius=3.0))
    beta_weight: float = 1.0
    deadlock_window: int = 30
    perturb_steps: int = 12
    max_escapes: int = 6
    escape_single_joint: bool = True
    retries: int = 3
    max_rounds: int = 25
    local_samples: int = 2000
    local_max_robots: int = 8
    local_resolution_deg: float = 1.0
    buffer_mm: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if self.method not in METHODS:
            raise InputError(f"method: expected one of {', '.join(METHODS)}, got {self.method!r}")
        if self.direction not in DIRECTIONS:
            raise InputError(
                f"direction: expected one of {', '.join(DIRECTIONS)}, got {self.direction!r}"
            )
        for name, kind in NESTED.items():
            if not isinstance(getattr(self, name), kind):
                raise InputError(
                    f"{name}: expected a {kind.__name__}, got {type(getattr(self, name)).__name__}"
                )
        for name in ("speed_deg_s", "step_deg", "length_scale_mm", "beta_weight"):
            positive(name, getattr(self, name))
        positive("buffer_mm", self.buffer_mm, strict=False)
        if not isinstance(self.escape_single_joint, bool):
            raise InputError(
                f"escape_single_joint: must be true or false, got {self.escape_single_joint!r}"
            )
        for name in ("speed_alpha_deg_s", "speed_beta_deg_s", "accel_deg_s2"):
            if getattr(self, name) is not None:
                positive(name, getattr(self, name))
        for name, (lo, hi), unit in (
            ("speed_deg_s", SPEED_RANGE_DEG_S, "deg/s"),
            ("speed_alpha_deg_s", SPEED_RANGE_DEG_S, "deg/s"),
            ("speed_beta_deg_s", SPEED_RANGE_DEG_S, "deg/s"),
            ("step_deg", STEP_RANGE_DEG, "deg per step"),
            ("local_resolution_deg", LOCAL_RESOLUTION_RANGE_DEG, "deg"),
        ):
            value = getattr(self, name)
            if value is not None and not lo <= value <= hi:
                raise InputError(f"{name}: must be from {lo:g} to {hi:g} {unit}, got {value!r}")
        for name in ("max_steps", "deadlock_window", "perturb_steps", "max_rounds"):
            integer(name, getattr(self, name), 1)
        integer("local_max_robots", self.local_max_robots, 1)
        positive("local_resolution_deg", self.local_resolution_deg)
        for name in ("max_escapes", "retries", "seed", "local_samples"):
            integer(name, getattr(self, name), 0)
        a = self.association
        if not (a in ("total", "none") or (isinstance(a, str) and a.isdigit() and int(a) >= 1)):
            raise InputError(
                f"association: expected 'total', 'none' or a coalition count, got {a!r}"
            )

    @property
    def dt(self) -> float:
        """Seconds per step."""
        return self.step_deg / self.speed_deg_s

    @property
    def joint_speeds_deg_s(self) -> tuple[float, float]:
        """The hardware speed limits (alpha, beta) of exported trajectories (deg/s)."""
        a, b = self.speed_alpha_deg_s, self.speed_beta_deg_s
        return (self.speed_deg_s if a is None else a, self.speed_deg_s if b is None else b)

    @property
    def max_step_rad(self) -> float:
        """Largest joint move per step (rad)."""
        return math.radians(self.step_deg)

    def to_dict(self) -> dict:
        """JSON-ready flat dictionary of every setting; nested ones as ``mnf.lambda2``."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in NESTED:
                out.update({f"{f.name}.{k}": v for k, v in dataclasses.asdict(value).items()})
            else:
                out[f.name] = value
        return out

    @classmethod
    def from_dict(cls, d: dict) -> RunConfig:
        """Build from a flat dictionary (as :meth:`to_dict` writes), rejecting unknown keys.

        Missing settings take their defaults; the names of older files
        (:data:`LEGACY_NAMES`: ``lambda2``, ``confinement``, ...) are read as their
        nested settings.
        """
        return cls().with_values(d)

    def with_values(self, values: dict) -> RunConfig:
        """A copy with the settings of ``values`` (flat names, ``mnf.lambda2`` for nested).

        Raises
        ------
        InputError
            Unknown name, or a value the settings' validation refuses (the message
            names the setting as written, e.g. ``mnf.alpha``).
        """
        top: dict = {}
        nested: dict[str, dict] = {name: {} for name in NESTED}
        for key, value in values.items():
            name = LEGACY_NAMES.get(key, key)
            head, dot, sub = name.partition(".")
            if dot and head in NESTED and sub in {f.name for f in fields(NESTED[head])}:
                nested[head][sub] = value
            elif not dot and name in {f.name for f in fields(self)} and name not in NESTED:
                top[name] = value
            else:
                raise InputError(f"config: unknown setting {key!r}")
        for head, sub in nested.items():
            if sub:
                try:
                    top[head] = dataclasses.replace(getattr(self, head), **sub)
                except InputError as exc:
                    raise InputError(f"{head}.{exc.detail}") from None
        return dataclasses.replace(self, **top)


def setting_names() -> dict[str, str]:
    """Every setting's flat name and its type (as written in the dataclasses)."""
    out = {}
    for f in fields(RunConfig):
        if f.name in NESTED:
            out.update({f"{f.name}.{g.name}": str(g.type) for g in fields(NESTED[f.name])})
        else:
            out[f.name] = str(f.type)
    return out
