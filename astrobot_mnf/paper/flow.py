"""Pure gradient descent in continuous time: the flow dq_i/dt = -g grad phi_i(q).

The paper's agents have first-order dynamics dq_i/dt = u_i and are driven by
"standard gradient descent" on their own potential. With one gain g shared by all
agents and both methods, convergence times of this flow are a property of the
potentials alone (g only rescales time, so kappa does not depend on it).

A fixed-step Euler scheme is not usable for it: the 1/d^2 repulsion makes the
flow stiff near objects (a step that is fine in free space throws an agent across
the map next to an obstacle). The flow is therefore integrated with explicit
Euler steps whose length adapts: every step lasts ``dt = min(dt_max, c s_max / v)``,
with v the fastest speed of any moving agent, so no agent moves more than
``s_max`` per step and time advances by the true flow time; ``c`` in (0, 1] halves
whenever some agent's velocity reverses from one step to the next (the symptom
of an Euler step beyond the stability limit of a narrow valley) and recovers by
25% per step otherwise. Times are reported in
flow time units (gain 1 means potential units per length^2 per time).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from astrobot_mnf.coordination.gradient import (
    check_fraction,
    limit_to_clearance,
    point_outcome,
    safe_arrivals,
    stalled,
    start,
)
from astrobot_mnf.coordination.outcome import FieldOutcome
from astrobot_mnf.coordination.planner import Problem, check_agents, check_fixed_goal
from astrobot_mnf.errors import InputError
from astrobot_mnf.validation import integer, positive


@dataclass(frozen=True)
class FlowConfig:
    """Settings of :func:`gradient_flow`.

    Attributes
    ----------
    gain : float
        The shared gain g of dq/dt = -g grad phi (> 0).
    s_max : float
        Largest displacement of any agent in one integration step (> 0).
    dt_max : float
        Longest integration step in flow time (> 0).
    max_steps : int
        Integration step limit (the run is censored there).
    tolerance : float
        Arrival radius: an agent within it is snapped to its target and stops.
    deadlock_window : int
        Steps over which progress is measured.
    deadlock_threshold : float
        An agent whose error decreased by no more than this over the window, and
        which moved no farther than this over it, stops,
        provided the window also spans at least ``deadlock_time_fraction`` of the
        elapsed flow time (a window of tiny steps, forced by another agent next to
        an obstacle, says nothing about a slow agent).
    deadlock_time_fraction : float
        See ``deadlock_threshold`` (> 0).
    clearance_fraction : float or None
        If set (in (0, 1)), an agent whose Euler step would be longer than this
        fraction of its nearest clearance moves only that far (a speed saturation
        near contact; every other agent follows the flow); below 1/2 no pair can
        reach contact in one step. Shortening the shared step instead lets one
        agent squeezed between two objects freeze the flow's clock for everyone.
    """

    gain: float = 1.0
    s_max: float = 0.02
    dt_max: float = 1e3
    max_steps: int = 20000
    tolerance: float = 0.05
    deadlock_window: int = 500
    deadlock_threshold: float = 1e-3
    deadlock_time_fraction: float = 0.1
    clearance_fraction: float | None = None

    def __post_init__(self):
        check_fraction(self.clearance_fraction)
        names = ("gain", "s_max", "dt_max", "tolerance", "deadlock_threshold")
        for name in names + ("deadlock_time_fraction",):
            positive(name, getattr(self, name))
        for name in ("max_steps", "deadlock_window"):
            integer(name, getattr(self, name), 1)


class GradientFlow:
    """The paper's gradient flow (:func:`gradient_flow`) as a
    :class:`~astrobot_mnf.coordination.planner.Planner` on a point scene.

    The scene carries the targets (a problem's goal must be them) and every agent
    moves; the outcome's ``clock`` holds the flow time of every integration step.
    """

    name = "gradient-flow"

    def __init__(self, scene, potential, config: FlowConfig):
        self.scene, self.potential, self.config = scene, potential, config

    def solve(self, problem: Problem) -> FieldOutcome:
        """:func:`gradient_flow` from ``problem.start``."""
        check_agents(problem, self.scene.n_agents)
        check_fixed_goal(problem, self.scene.targets)
        if not problem.active.all():
            raise InputError("active: the gradient flow moves every agent of its scene")
        return gradient_flow(self.scene, self.potential, self.config, problem.start)


def gradient_flow(scene, potential, config: FlowConfig, q0: np.ndarray) -> FieldOutcome:
    """Integrate dq_i/dt = -g grad phi_i for every agent until all arrive or stall.

    Parameters
    ----------
    scene : Scene
    potential : object
        ``prepare(scene, q0)`` (optional), ``gradient(q, dist)``.
    config : FlowConfig
    q0 : ndarray, shape (N, 2)

    Returns
    -------
    FieldOutcome
        ``paths`` at every integration step, ``clock`` their flow times (so
        ``convergence_time()`` are arrival times and ``motion_time_s`` the end
        time), ``failure`` ``deadlock`` or ``step-limit`` for agents that never
        arrived, ``collisions`` the contacts summed over the steps.
    """
    q, targets = start(scene, potential, q0)
    n = scene.n_agents
    err = np.linalg.norm(q - targets, axis=1)
    reached = err <= config.tolerance
    q[reached] = targets[reached]
    conv = np.where(reached, 0, -1)
    dead = np.zeros(n, dtype=bool)
    history, clock, where = [err.copy()], [0.0], [q.copy()]
    t, step, collisions, scale = 0.0, 0, 0, 1.0
    last_vel = np.zeros_like(q)
    dist = scene.distances(q)
    while step < config.max_steps and not np.all(reached | dead):
        step += 1
        moving = ~(reached | dead)
        vel = -config.gain * potential.gradient(q, dist)
        vel[~moving] = 0.0
        # Explicit Euler zigzags across a narrow valley once a step exceeds its
        # stability limit; a velocity that reverses is the symptom, so the step
        # shrinks then and grows back slowly while none does.
        reversed_ = np.any(np.einsum("ij,ij->i", vel, last_vel) < 0)
        scale = max(scale * 0.5, 1e-4) if reversed_ else min(1.0, scale * 1.25)
        last_vel = vel
        vmax = float(np.max(np.linalg.norm(vel, axis=1)))
        dt = config.dt_max if vmax <= 0 else min(config.dt_max, scale * config.s_max / vmax)
        move = limit_to_clearance(scene, dist, dt * vel, config.clearance_fraction)
        q = np.clip(q + move, scene.lower, scene.upper)
        t += dt
        err = np.linalg.norm(q - targets, axis=1)
        arrive = moving & (err <= config.tolerance)
        snap = safe_arrivals(scene, q, targets, arrive, config.clearance_fraction)
        q[snap] = targets[snap]
        err[snap] = 0.0
        reached |= arrive
        conv[arrive] = step
        w = config.deadlock_window
        stall = stalled(history, err, step, w, config.deadlock_threshold)
        if stall is not None and t - clock[step - w] >= config.deadlock_time_fraction * t:
            # Stalled: neither closer to the target nor anywhere else (an agent on a
            # detour round an obstacle gains no ground but does move).
            still = np.linalg.norm(q - where[step - w], axis=1) <= config.deadlock_threshold
            dead |= still & stall & ~reached
        history.append(err)
        clock.append(t)
        where.append(q.copy())
        dist = scene.distances(q)
        collisions += int(np.count_nonzero(dist.pair <= 0) + np.count_nonzero(dist.obstacle <= 0))
    return point_outcome(
        n, targets, reached, conv, dead, where, config.dt_max, collisions, potential,
        clock=np.array(clock),
    )  # fmt: skip
