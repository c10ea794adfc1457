"""Guarded potential descent of many robots in joint space (the per-step loop).

Every step, all moving robots follow the negative gradient of their own potential
(MNF or DNF) at full joint speed, the guard (``guard.py``) refuses or degrades the
moves that could collide, and robots that stop making progress try random escape
manoeuvres before they are declared deadlocked. The loop is vectorized over robots
and pairs; only pairs with a moving robot are evaluated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.coordination.config import RunConfig
from astrobot_mnf.coordination.guard import FALLBACKS, MotionGuard
from astrobot_mnf.potentials import DNF, MNF, Association, DNFParams, MNFParams
from astrobot_mnf.scenes.astrobots import AstrobotScene


@dataclass
class Descent:
    """Outcome of one guarded descent.

    Attributes
    ----------
    path : ndarray, shape (T+1, N, 2)
        Joint angles (rad) of every robot at every step.
    reached : ndarray of bool, shape (N,)
        The robot is exactly at its goal at the end.
    deadlocked : ndarray of bool, shape (N,)
        The robot gave up after ``max_escapes`` escape manoeuvres.
    escapes : ndarray of int, shape (N,)
        Escape manoeuvres started by each robot.
    fallbacks : ndarray of int, shape (len(FALLBACKS),)
        Robot-steps per guard outcome (index into ``guard.FALLBACKS``).
    """

    path: np.ndarray
    reached: np.ndarray
    deadlocked: np.ndarray
    escapes: np.ndarray
    fallbacks: np.ndarray

    @property
    def steps(self) -> int:
        """Number of steps taken."""
        return len(self.path) - 1


def make_potential(config: RunConfig, n: int):
    """The potential object of ``config.method`` for ``n`` robots."""
    if config.method == "dnf":
        return DNF(
            DNFParams(k=config.dnf_k, sensing_radius=config.dnf_sensing_mm / config.length_scale_mm)
        )
    a = config.association
    assoc = (
        Association.total(n)
        if a == "total"
        else Association.none(n)
        if a == "none"
        else Association.uniform(n, min(int(a), n))
    )
    return MNF(
        MNFParams(
            lambda1=config.lambda1,
            lambda2=config.lambda2,
            lambda3=config.lambda3,
            beta=config.kernel_beta,
            alpha=config.alpha,
        ),
        assoc,
    )


def descend(
    model: CollisionModel,
    q0: np.ndarray,
    goals: np.ndarray,
    active: np.ndarray,
    config: RunConfig,
    rng: np.random.Generator,
) -> Descent:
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
    Descent
    """
    n = model.n_robots
    active = np.asarray(active, bool) & model.online
    goals = np.where(active[:, None], goals, q0)
    scene = AstrobotScene(model, goals, config.length_scale_mm)
    scene.set_live(active)
    potential = make_potential(config, n)
    potential.prepare(scene, q0)
    guard = MotionGuard(model)
    step_max = config.max_step_rad
    precond = np.array([1.0, config.beta_weight])
    P, F = len(model.rr_pairs), len(model.rf_pairs)
    c_rr, c_rf, c_bd = np.full(P, np.inf), np.full(F, np.inf), np.full(n, np.inf)

    def c_old(rr, rf, bd):
        return c_rr[rr], c_rf[rf], c_bd[bd]

    q = np.array(q0, dtype=float)
    reached = ~active | np.all(q == goals, axis=1)
    dead = np.zeros(n, bool)
    err = np.linalg.norm(q - goals, axis=1)
    best, since = err.copy(), np.zeros(n, int)
    escapes, esc_left = np.zeros(n, int), np.zeros(n, int)
    esc_dir = np.zeros((n, 2))
    fallbacks = np.zeros(len(FALLBACKS), int)
    path = [q.copy()]
    for _ in range(config.max_steps):
        moving = ~(reached | dead)
        if not moving.any():
            break
        scene.set_live(moving)
        dist = scene.distances(q)
        raw = scene.last
        c_rr[scene.rr_idx], c_rf[scene.rf_idx] = raw.rr, raw.rf
        if raw.bd is not None:
            c_bd[scene.bd_idx] = raw.bd
        # preconditioned descent: beta_weight > 1 makes beta fold first (a metric
        # on joint space; still a descent direction of the same potential)
        d = -potential.gradient(q, dist) * precond
        # a joint at its limit cannot follow a push beyond it: drop that component
        # before normalising, so the free joint moves at full speed
        d[((q <= scene.lower) & (d < 0)) | ((q >= scene.upper) & (d > 0))] = 0.0
        size = np.abs(d).max(axis=1)
        # full joint speed along the descent direction (the speed limit is the clip)
        d *= (step_max / np.where(size > 0, size, np.inf))[:, None]
        esc = moving & (esc_left > 0)
        d[esc] = esc_dir[esc]
        rem = goals - q
        near = moving & (np.abs(rem).max(axis=1) <= step_max)
        d[near] = rem[near]
        prop = np.where(moving[:, None], np.clip(q + d, scene.lower, scene.upper), q)
        q, level = guard(q, prop, moving, c_old)
        fallbacks += np.bincount(level[moving], minlength=len(FALLBACKS))
        err = np.linalg.norm(q - goals, axis=1)
        reached |= moving & np.all(q == goals, axis=1)
        # progress means gaining 1 % of a step on the best so far: robots creeping
        # by the guard's shortest moves are stuck, not converging
        better = err < best - 0.01 * step_max
        best = np.minimum(best, err)
        since = np.where(better, 0, since + 1)
        esc_left = np.maximum(esc_left - 1, 0)
        stuck = moving & ~reached & (since >= config.deadlock_window) & (esc_left == 0)
        give_up = stuck & (escapes >= config.max_escapes)
        dead |= give_up
        start = np.flatnonzero(stuck & ~give_up)
        if start.size:
            theta = rng.uniform(0.0, 2 * np.pi, start.size)
            u = np.stack([np.cos(theta), np.sin(theta)], axis=1)
            if config.escape_single_joint:
                # the first two escapes move one joint straight to its goal: beta, then
                # alpha (a robot whose descent mixes both often slides into a
                # neighbour that a single-joint move would avoid); then random
                rem = np.sign(goals[start] - q[start])
                first, second = escapes[start] == 0, escapes[start] == 1
                u[first] = np.stack([np.zeros(first.sum()), rem[first, 1]], axis=1)
                u[second] = np.stack([rem[second, 0], np.zeros(second.sum())], axis=1)
                dead_end = ~np.any(u != 0, axis=1)  # that joint is already there
                u[dead_end] = np.stack([np.cos(theta[dead_end]), np.sin(theta[dead_end])], 1)
            esc_dir[start] = u * (step_max / np.abs(u).max(axis=1))[:, None]
            esc_left[start] = config.perturb_steps
            escapes[start] += 1
            since[start] = 0
        path.append(q.copy())
    dead |= ~reached
    return Descent(
        path=np.array(path),
        reached=reached,
        deadlocked=dead & active,
        escapes=escapes,
        fallbacks=fallbacks,
    )
