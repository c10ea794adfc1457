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
    safe_arrivals,
    start,
)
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


@dataclass
class FlowRun:
    """Outcome of :func:`gradient_flow` (the same fields the paper metrics read).

    Attributes
    ----------
    reached : ndarray of bool, shape (N,)
    times : ndarray, shape (N,)
        Flow time of each agent's arrival, NaN if it never arrived.
    t_end : float
        Flow time at which the run ended (the censoring time of the others).
    steps : int
    collisions : int
        Contacts summed over the integration steps.
    deadlocked : ndarray of bool, shape (N,)
    method : str
    q_end : ndarray, shape (N, 2)
        Final configuration.
    """

    reached: np.ndarray
    times: np.ndarray
    t_end: float
    steps: int
    collisions: int
    deadlocked: np.ndarray
    method: str
    q_end: np.ndarray | None = None


def gradient_flow(scene, potential, config: FlowConfig, q0: np.ndarray) -> FlowRun:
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
    FlowRun
    """
    q, targets = start(scene, potential, q0)
    n = scene.n_agents
    err = np.linalg.norm(q - targets, axis=1)
    reached = err <= config.tolerance
    q[reached] = targets[reached]
    times = np.where(reached, 0.0, np.nan)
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
        times[arrive] = t
        w = config.deadlock_window
        if step >= w and t - clock[step - w] >= config.deadlock_time_fraction * t:
            # Stalled: neither closer to the target nor anywhere else (an agent on a
            # detour round an obstacle gains no ground but does move).
            thr = config.deadlock_threshold
            still = np.linalg.norm(q - where[step - w], axis=1) <= thr
            dead |= still & ((history[step - w] - err) <= thr) & ~reached
        history.append(err)
        clock.append(t)
        where.append(q.copy())
        dist = scene.distances(q)
        collisions += int(np.count_nonzero(dist.pair <= 0) + np.count_nonzero(dist.obstacle <= 0))
    return FlowRun(
        reached=reached,
        times=times,
        t_end=t,
        steps=step,
        collisions=int(collisions),
        deadlocked=dead,
        method=getattr(potential, "name", "potential"),
        q_end=q,
    )
