"""Guarded potential descent of many robots in joint space (the per-step loop).

Every step, all moving robots follow the negative gradient of their own potential
(MNF or DNF) at full joint speed, the guard (``guard.py``) refuses or degrades the
moves that could collide, and robots that stop making progress try random escape
manoeuvres before they are declared deadlocked. The loop is vectorized over robots
and pairs; only pairs with a moving robot are evaluated.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from astrobot_mnf import kernels
from astrobot_mnf import numerics as nm
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.pairs import ClearanceCache
from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.direction import propose
from astrobot_mnf.coordination.guard import FALLBACKS, MotionGuard
from astrobot_mnf.coordination.joint_regions import RegionLimit
from astrobot_mnf.coordination.outcome import Failure, FieldOutcome
from astrobot_mnf.coordination.planner import Problem, check_agents
from astrobot_mnf.potentials import DNF, MNF, Association
from astrobot_mnf.scenes.astrobots import AstrobotScene


def make_potential(config: RunConfig, n: int):
    """The potential object of ``config.method`` for ``n`` robots."""
    if config.method == "dnf":
        # the scene's clearances are in units of length_scale_mm; the radius is in mm
        radius = config.dnf.sensing_radius / config.length_scale_mm
        return DNF(dataclasses.replace(config.dnf, sensing_radius=radius))
    a = config.association
    assoc = (
        Association.total(n)
        if a == "total"
        else Association.none(n)
        if a == "none"
        else Association.uniform(n, min(int(a), n))
    )
    return MNF(config.mnf, assoc)


def descend(
    model: CollisionModel,
    q0: np.ndarray,
    goals: np.ndarray,
    active: np.ndarray,
    config: RunConfig,
    rng: np.random.Generator,
) -> FieldOutcome:
    """Drive the ``active`` robots from ``q0`` to ``goals``; the others stand still.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout.
    q0 : ndarray, shape (N, 2)
        Collision-free start (rad).
    goals : ndarray, shape (N, 2)
        Goal of each robot (rad); rows of inactive robots are ignored.
    active : ndarray of bool, shape (N,)
        Robots that move.
    config : RunConfig
        Speeds, step limit, potential factors, deadlock settings.
    rng : numpy.random.Generator
        Source of the escape directions.

    Returns
    -------
    FieldOutcome
        ``target_angles`` are the goals, ``has_target`` the active robots, ``failure``
        is :attr:`Failure.DEADLOCK` for the robots that gave up; ``strategy`` holds the total
        ``escapes`` and the robot-steps per guard level (``guard_levels``).
    """
    n = model.n_robots
    active = np.asarray(active, bool) & model.online
    goals = np.where(active[:, None], goals, q0)
    scene = AstrobotScene(model, goals, config.length_scale_mm)
    scene.set_live(active)
    potential = make_potential(config, n)
    potential.prepare(scene, q0)
    gradient = potential_gradient(potential, scene)
    cache = ClearanceCache(model)
    guard = MotionGuard(model, cache)
    regions = RegionLimit.of(model)  # None: no robot has a forbidden joint region
    step_max = config.max_step_rad
    precond = np.array([1.0, config.beta_weight])
    step_move = _step_move()
    q = np.array(q0, dtype=float)
    reached = ~active | np.all(q == goals, axis=1)
    esc = _Escapes(n, config, step_max, rng)
    best = np.linalg.norm(q - goals, axis=1)
    fallbacks = np.zeros(len(FALLBACKS), int)
    path = [q.copy()]
    for _ in range(config.max_steps):
        moving = ~(reached | esc.dead)
        if not moving.any():
            break
        scene.set_live(moving)
        measured = scene.measure(q)
        cache.update(measured)
        # preconditioned descent: beta_weight > 1 makes beta fold first (a metric
        # on joint space; still a descent direction of the same potential)
        prop = step_move(
            q, gradient(q, measured), precond, scene.lower, scene.upper, goals,
            step_max, moving, esc.left > 0, esc.dir,
        )  # fmt: skip
        if regions is not None:  # go around the forbidden regions instead of stopping
            prop = regions.slide(q, prop, goals, step_max, moving, scene.lower, scene.upper)
        q, level = guard(q, prop, moving)
        fallbacks += np.bincount(level[moving], minlength=len(FALLBACKS))
        e = q - goals
        err = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])  # = norm(axis=1), bit for bit
        reached |= moving & (e[:, 0] == 0) & (e[:, 1] == 0)
        # progress means gaining 1 % of a step on the best so far: robots creeping
        # by the guard's shortest moves are stuck, not converging
        better = err < best - 0.01 * step_max
        best = np.minimum(best, err)
        esc.tick(moving & ~reached, better, q, goals)
        path.append(q.copy())
    dead = (esc.dead | ~reached) & active
    paths = np.array(path)
    return FieldOutcome(
        robot_ids=model.arrays.ids.copy(),
        has_target=active,
        target_angles=goals,
        reached=reached & active,
        convergence_step=last_move_step(paths, reached & active),
        failure=np.where(dead, Failure.DEADLOCK.value, ""),
        blocking=np.full((n, 0), -1, dtype=np.int64),
        paths=paths,
        dt=config.dt,
        method=config.method,
        strategy={"escapes": int(esc.count.sum()), "guard_levels": [int(v) for v in fallbacks]},
    )


class GuardedDescent:
    """The astrobot descent as a :class:`~astrobot_mnf.coordination.planner.Planner`.

    Parameters
    ----------
    model : CollisionModel
        The layout's collision model (robots, obstacles, boundary).
    config : RunConfig
        Potential, speeds, step limit and deadlock settings.
    rng : numpy.random.Generator
        Source of the escape directions (one stream per planning run).
    """

    name = "guarded-descent"

    def __init__(self, model: CollisionModel, config: RunConfig, rng: np.random.Generator):
        self.model, self.config, self.rng = model, config, rng

    def solve(self, problem: Problem) -> FieldOutcome:
        """:func:`descend` from ``problem.start`` to ``problem.goal`` (active robots)."""
        check_agents(problem, self.model.n_robots)
        return descend(
            self.model, problem.start, problem.goal, problem.active, self.config, self.rng
        )


def potential_gradient(potential, scene: AstrobotScene):
    """``gradient(q, measurement)`` of the potential: compiled for the MNF, else numpy.

    Both give the same values bit for bit (``potentials.compiled``); the compiled one
    skips the full pair arrays in which unmeasured pairs read as far. An MNF with
    wall terms (``MNF(walls=True)``, the point scenes' option) has no compiled form.
    """
    if isinstance(potential, MNF) and not potential.walls and kernels.compiled():
        from astrobot_mnf.potentials.compiled import CompiledMNFGradient

        return CompiledMNFGradient(potential, scene.scale)
    return lambda q, m: potential.gradient(q, scene.to_distances(m))


def _step_move():
    """Each step's proposed moves: compiled or the numpy reference (the same values)."""
    if kernels.compiled():
        from astrobot_mnf.coordination.direction_compiled import propose_compiled

        return propose_compiled
    return propose


def last_move_step(path: np.ndarray, reached: np.ndarray) -> np.ndarray:
    """Per robot, the step after which it no longer moves (reached robots; -1 otherwise)."""
    moved = np.any(path != path[-1], axis=2)  # (T+1, N): not yet at the final angles
    last = np.where(moved.any(axis=0), moved.shape[0] - 1 - np.argmax(moved[::-1], axis=0), -1)
    return np.where(reached, last + 1, -1)


class _Escapes:
    """Deadlock detection and the escape manoeuvres of stuck robots.

    A robot that has not set a new best distance to its goal for
    ``deadlock_window`` steps starts an escape of ``perturb_steps`` steps; after
    ``max_escapes`` escapes it gives up (``dead``).
    """

    def __init__(self, n: int, config: RunConfig, step_max: float, rng: np.random.Generator):
        self.config, self.step_max, self.rng = config, step_max, rng
        self.since = np.zeros(n, int)
        self.count = np.zeros(n, int)
        self.left = np.zeros(n, int)
        self.dir = np.zeros((n, 2))
        self.dead = np.zeros(n, bool)

    def tick(self, trying, better, q, goals) -> None:
        """Advance one step: count stalls, start escapes, give up."""
        cfg = self.config
        self.since = np.where(better, 0, self.since + 1)
        self.left = np.maximum(self.left - 1, 0)
        stuck = trying & (self.since >= cfg.deadlock_window) & (self.left == 0)
        give_up = stuck & (self.count >= cfg.max_escapes)
        self.dead |= give_up
        start = np.flatnonzero(stuck & ~give_up)
        if not start.size:
            return
        theta = self.rng.uniform(0.0, 2 * np.pi, start.size)
        st, ct = nm.sincos(theta)
        u = np.stack([ct, st], axis=1)
        if cfg.escape_single_joint:
            # the first two escapes move one joint straight to its goal: beta, then
            # alpha (a robot whose descent mixes both often slides into a
            # neighbour that a single-joint move would avoid); then random
            rem = np.sign(goals[start] - q[start])
            first, second = self.count[start] == 0, self.count[start] == 1
            u[first] = np.stack([np.zeros(first.sum()), rem[first, 1]], axis=1)
            u[second] = np.stack([rem[second, 0], np.zeros(second.sum())], axis=1)
            dead_end = ~np.any(u != 0, axis=1)  # that joint is already there
            u[dead_end] = np.stack([ct[dead_end], st[dead_end]], 1)
        self.dir[start] = u * (self.step_max / np.abs(u).max(axis=1))[:, None]
        self.left[start] = cfg.perturb_steps
        self.count[start] += 1
        self.since[start] = 0
