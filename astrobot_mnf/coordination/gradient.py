"""Gradient-descent coordinator: the paper's Algorithm 1, all agents stepping together."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from astrobot_mnf.coordination.guard import Guard, Unguarded
from astrobot_mnf.coordination.outcome import Failure, FieldOutcome
from astrobot_mnf.coordination.planner import Problem, check_agents, check_fixed_goal
from astrobot_mnf.errors import InputError
from astrobot_mnf.scenes.base import Scene
from astrobot_mnf.validation import integer, positive


@dataclass(frozen=True)
class CoordinatorConfig:
    """Settings of :func:`coordinate`.

    Attributes
    ----------
    gamma : float
        Step factor: the raw step is ``-gamma * gradient``.
    max_step : float or tuple of 2 floats
        Largest displacement per step and dimension (a speed limit times dt). A
        longer step is scaled down as a whole, keeping its direction.
    dt : float
        Time per step (convergence times are steps * dt).
    max_steps : int
        Step limit.
    tolerance : float
        An agent with |e_i| <= tolerance is snapped to its target and stops.
    deadlock_window : int
        Steps over which progress is measured.
    deadlock_threshold : float
        An agent whose |e_i| decreased by no more than this over the last window
        (and is not at target) is deadlocked and stops.
    clearance_fraction : float or None
        If set (in (0, 1)), each agent's step is also shortened to at most this
        fraction of its smallest clearance (:meth:`Scene.nearest_clearance`). With
        a fraction below 1/2 no pair can reach contact in one step (each of two
        agents closes at most that fraction of the gap), so the discrete run keeps
        the continuous flow's collision freedom; ``None`` leaves steps as they are.
    """

    gamma: float = 1.0
    max_step: float | tuple[float, float] = 0.05
    dt: float = 1.0
    max_steps: int = 5000
    tolerance: float = 0.05
    deadlock_window: int = 200
    deadlock_threshold: float = 1e-3
    clearance_fraction: float | None = None

    def __post_init__(self):
        check_fraction(self.clearance_fraction)
        ms = np.broadcast_to(np.asarray(self.max_step, dtype=float), (2,))
        for name in ("gamma", "dt", "tolerance", "deadlock_threshold"):
            positive(name, getattr(self, name))
        if not np.all(np.isfinite(ms) & (ms > 0)):
            raise InputError(f"max_step: must be > 0, got {self.max_step!r}")
        for name in ("max_steps", "deadlock_window"):
            integer(name, getattr(self, name), 1)


def start(scene: Scene, potential, q0) -> tuple[np.ndarray, np.ndarray]:
    """Validate the start ``q0`` (N, 2), prepare the potential, return ``(q, targets)``.

    The common beginning of every point-scene planner (Algorithm 1 here, the paper's
    continuous gradient flow in ``paper/flow.py``).
    """
    q = np.array(q0, dtype=float)
    n = scene.n_agents
    if q.shape != (n, 2) or not np.all(np.isfinite(q)):
        raise InputError(f"q0: expected a finite ({n}, 2) array, got shape {q.shape}")
    if hasattr(potential, "prepare"):
        potential.prepare(scene, q)
    return q, np.asarray(scene.targets, dtype=float)


def clip_steps(step: np.ndarray, max_step: np.ndarray) -> np.ndarray:
    """Scale each row of ``step`` (N, 2) so no component exceeds ``max_step`` (2,)."""
    ratio = np.max(np.abs(step) / max_step, axis=1)
    return step / np.maximum(ratio, 1.0)[:, None]


def check_fraction(value) -> None:
    """Validate a ``clearance_fraction`` setting (None, or a number in (0, 1))."""
    if value is not None and not (isinstance(value, int | float) and 0.0 < value < 1.0):
        raise InputError(f"clearance_fraction: expected None or a number in (0, 1), got {value!r}")


#: Below this clearance an agent under a clearance limit does not move at all. In exact
#: arithmetic the limit alone keeps every clearance positive; in floating point a pair
#: that keeps pushing shrinks its gap by 5x per step and reaches round-off (about 1e-16
#: of a centre distance near 0.4) in some twenty steps, which reads as contact.
CONTACT_EPS = 1e-9


def clearance_room(near: np.ndarray, fraction: float) -> np.ndarray:
    """How far each agent may move: ``fraction`` of its nearest clearance, 0 at or below
    :data:`CONTACT_EPS`."""
    return np.where(near > CONTACT_EPS, fraction * near, 0.0)


def limit_to_clearance(scene: Scene, dist, step: np.ndarray, fraction) -> np.ndarray:
    """Shorten each row of ``step`` to at most ``fraction`` of that agent's nearest clearance.

    Returns ``step`` unchanged when ``fraction`` is None.
    """
    if fraction is None:
        return step
    room = clearance_room(scene.nearest_clearance(dist), fraction)
    length = np.linalg.norm(step, axis=1)
    scale = np.where(length > room, room / np.maximum(length, 1e-300), 1.0)
    return step * scale[:, None]


def safe_arrivals(scene: Scene, q, targets, arrive, fraction) -> np.ndarray:
    """Which arriving agents may snap onto their target without risking contact.

    All of them when ``fraction`` is None; else those whose snap is no longer than
    ``fraction`` of their nearest clearance at ``q`` (the others still count as
    arrived, within the tolerance, and stay where they are).
    """
    if fraction is None or not arrive.any():
        return arrive
    room = clearance_room(scene.nearest_clearance(scene.distances(q)), fraction)
    return arrive & (np.linalg.norm(q - targets, axis=1) <= room)


def stalled(history: list, err: np.ndarray, step: int, window: int, threshold: float):
    """The deadlock rule of the point-scene planners (Algorithm 1 and the flow).

    An agent is stalled when its distance to the target shrank by no more than
    ``threshold`` over the last ``window`` steps: ``history[step - window] - err``,
    with ``history[k]`` the distances after step ``k``. ``None`` until ``window``
    steps have run.
    """
    if step < window:
        return None
    return (history[step - window] - err) <= threshold


def point_outcome(n, targets, reached, conv, dead, paths, dt, collisions, potential, **extra):
    """The :class:`FieldOutcome` of a point-scene run (agent indices as ids)."""
    failure = np.where(
        reached, "", np.where(dead, Failure.DEADLOCK.value, Failure.STEP_LIMIT.value)
    )
    return FieldOutcome(
        robot_ids=np.arange(n),
        has_target=np.ones(n, dtype=bool),
        target_angles=targets,
        reached=reached,
        convergence_step=conv,
        failure=failure,
        blocking=np.full((n, 0), -1, dtype=np.int64),
        paths=np.array(paths),
        dt=dt,
        collisions=int(collisions),
        method=getattr(potential, "name", "potential"),
        **extra,
    )


class Algorithm1:
    """The paper's Algorithm 1 (:func:`coordinate`) as a
    :class:`~astrobot_mnf.coordination.planner.Planner` on a point or astrobot scene.

    The scene carries the targets, so a problem's goal must be the scene's targets;
    its start is the start configuration and every agent moves.
    """

    name = "algorithm-1"

    def __init__(self, scene: Scene, potential, config: CoordinatorConfig, guard=None):
        self.scene, self.potential, self.config, self.guard = scene, potential, config, guard

    def solve(self, problem: Problem) -> FieldOutcome:
        """:func:`coordinate` from ``problem.start``."""
        check_agents(problem, self.scene.n_agents)
        check_fixed_goal(problem, self.scene.targets)
        if not problem.active.all():
            raise InputError("active: Algorithm 1 moves every agent of its scene")
        return coordinate(self.scene, self.potential, self.config, problem.start, self.guard)


def coordinate(
    scene: Scene, potential, config: CoordinatorConfig, q0: np.ndarray, guard: Guard | None = None
) -> FieldOutcome:
    """Drive every agent down its own potential until all reach, deadlock, or time runs out.

    Parameters
    ----------
    scene : Scene
        Agents, targets, bounds and clearances.
    potential : object
        Has ``value(q, dist)`` and ``gradient(q, dist)``; ``prepare(scene, q0)``
        is called first when present.
    config : CoordinatorConfig
    q0 : array_like, shape (N, 2)
        Start configuration.
    guard : Guard, optional
        ``guard(q_old, q_proposed, moving) -> (q_accepted, level)``, e.g. to revert
        moves that would collide; default :class:`~astrobot_mnf.coordination.guard.Unguarded`.

    Returns
    -------
    FieldOutcome
        Agent indices as ids; ``failure`` is :attr:`Failure.DEADLOCK` for agents stopped by the
        deadlock detector and :attr:`Failure.STEP_LIMIT` for agents still moving at the step
        limit; ``collisions`` counts contacts summed over the recorded steps;
        ``potentials`` holds every agent's potential at every step.
    """
    t0 = time.perf_counter()
    guard = guard if guard is not None else Unguarded()
    q, targets = start(scene, potential, q0)
    n = scene.n_agents
    max_step = np.broadcast_to(np.asarray(config.max_step, dtype=float), (2,))
    w = config.deadlock_window

    err = np.linalg.norm(q - targets, axis=1)
    reached = err <= config.tolerance
    q[reached] = targets[reached]
    conv = np.where(reached, 0, -1)
    dead = np.zeros(n, dtype=bool)
    dist = scene.distances(q)
    paths, pots, errs = [q.copy()], [potential.value(q, dist)], [err]
    collisions = scene.collisions(q)
    step_no = 0
    while step_no < config.max_steps and not np.all(reached | dead):
        step_no += 1
        moving = ~(reached | dead)
        step = clip_steps(-config.gamma * potential.gradient(q, dist), max_step)
        step = limit_to_clearance(scene, dist, step, config.clearance_fraction)
        proposed = np.where(moving[:, None], q + step, q)
        proposed = np.clip(proposed, scene.lower, scene.upper)
        q, _ = guard(q, proposed, moving)
        err = np.linalg.norm(q - targets, axis=1)
        arrive = moving & (err <= config.tolerance)
        snap = safe_arrivals(scene, q, targets, arrive, config.clearance_fraction)
        q[snap] = targets[snap]
        err[snap] = 0.0
        reached |= arrive
        conv[arrive] = step_no
        stall = stalled(errs, err, step_no, w, config.deadlock_threshold)
        if stall is not None:
            dead |= stall & ~reached
        dist = scene.distances(q)
        paths.append(q.copy())
        pots.append(potential.value(q, dist))
        errs.append(err)
        collisions += scene.collisions(q)
    return point_outcome(
        n, targets, reached, conv, dead, paths, config.dt, collisions, potential,
        wall_s=time.perf_counter() - t0, potentials=np.array(pots),
    )  # fmt: skip
