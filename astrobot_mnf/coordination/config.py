"""The validated, frozen configuration of one astrobot coordination run."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from astrobot_mnf.errors import InputError
from astrobot_mnf.validation import integer, positive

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
        Joint speed limit (deg/s), the same for alpha and beta.
    step_deg : float
        Largest joint move per step (deg); the time step is ``step_deg / speed_deg_s``.
    max_steps : int
        Step limit of one descent.
    lambda1, lambda2, lambda3, kernel_beta : float
        MNF attractive, repulsive, associative and kernel factors (joint-space errors
        in rad, clearances in units of ``length_scale_mm``).
    confinement : float or None
        MNF confinement factor (the paper's alpha, > 1; not the joint angle);
        ``None`` solves alpha-dagger per robot (slow).
    association : str
        ``"total"``, ``"none"`` or ``"K"`` (an integer string): K uniform coalitions.
    length_scale_mm : float
        Clearances are divided by this before entering the potentials.
    dnf_k, dnf_sensing_mm : float
        DNF exponent and sensing radius (mm).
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
    max_steps: int = 1500
    lambda1: float = 1.0
    lambda2: float = 1.0
    lambda3: float = 0.001
    kernel_beta: float = 10.0
    confinement: float | None = 2.0
    association: str = "total"
    length_scale_mm: float = 1.0
    dnf_k: float = 2.0
    dnf_sensing_mm: float = 3.0
    beta_weight: float = 1.0
    deadlock_window: int = 30
    perturb_steps: int = 12
    max_escapes: int = 6
    escape_single_joint: bool = True
    retries: int = 3
    max_rounds: int = 25
    buffer_mm: float = 0.0
    seed: int = 0

    def __post_init__(self):
        if self.method not in METHODS:
            raise InputError(f"method: expected one of {', '.join(METHODS)}, got {self.method!r}")
        if self.direction not in DIRECTIONS:
            raise InputError(
                f"direction: expected one of {', '.join(DIRECTIONS)}, got {self.direction!r}"
            )
        for name in (
            "speed_deg_s",
            "step_deg",
            "lambda1",
            "lambda2",
            "kernel_beta",
            "length_scale_mm",
            "dnf_k",
            "dnf_sensing_mm",
            "beta_weight",
        ):
            positive(name, getattr(self, name))
        for name in ("lambda3", "buffer_mm"):
            positive(name, getattr(self, name), strict=False)
        if not isinstance(self.escape_single_joint, bool):
            raise InputError(
                f"escape_single_joint: must be true or false, got {self.escape_single_joint!r}"
            )
        if self.step_deg > 10:
            raise InputError(f"step_deg: at most 10 deg per step, got {self.step_deg!r}")
        if self.confinement is not None:
            positive("confinement", self.confinement)
            if self.confinement <= 1:
                raise InputError(f"confinement: must be > 1, got {self.confinement!r}")
        for name in ("max_steps", "deadlock_window", "perturb_steps", "max_rounds"):
            integer(name, getattr(self, name), 1)
        for name in ("max_escapes", "retries", "seed"):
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
    def max_step_rad(self) -> float:
        """Largest joint move per step (rad)."""
        return math.radians(self.step_deg)

    def to_dict(self) -> dict:
        """JSON-ready dictionary of every field."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> RunConfig:
        """Build from a dictionary, rejecting unknown keys."""
        known = {f.name for f in fields(cls)}
        extra = sorted(set(d) - known)
        if extra:
            raise InputError(f"config: unknown setting {extra[0]!r}")
        return cls(**d)
