"""The direct plan's timing: its two legs re-timed, then overlapped and verified.

A direct plan (``reconfigure.py``) is two legs. Leg 1 (start -> waypoints) is a forward
descent: every robot sets off at once and arrives on its waypoint when it gets there.
Leg 2 (waypoints -> targets) is a reverse plan played backwards: every robot leaves its
waypoint when it must to arrive with the others at the end. Leg 2 starts during leg 1,
at one offset for every robot, the earliest at which each robot is on its waypoint
before leg 2 moves it (:func:`earliest_overlap`). The plan's motion time is then
``max_i(arrive_i + need_i)``: robot i's arrival in leg 1 plus the time it spends moving
in leg 2 (:func:`arrivals_and_needs`). For two given legs that single offset is the
best timing there is: shifting one robot's leg 2 alone ends it no sooner. Time is won
inside the legs. The descents' detours (a neighbour's repulsion bends the arm's way,
an escape waits out the deadlock window) make the slowest robots 10-100 % slower than
their own joint travel (sdss-v-wok, docs/reconfiguration.md), and
:func:`retime_legs` shortens exactly those: the motion shortener
(``trajectories.shortcut``) works on each leg with the other leg's time as every
robot's *lag*, so it straightens the robots whose sum is largest, every change
certified collision-free against the neighbours; the two legs take turns.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.coordination.guarded import last_move_step
from astrobot_mnf.coordination.outcome import FieldOutcome
from astrobot_mnf.trajectories.localcheck import LocalCheck
from astrobot_mnf.trajectories.polyline import straight
from astrobot_mnf.trajectories.shortcut import ShortenConfig, shorten

#: Offsets of leg 2 tried after the earliest one, in steps, while below the end of
#: leg 1 (verified; a retimed leg often fits a few steps after the earliest).
OVERLAP_DELAYS = (0, 2, 4, 8, 16, 32, 64, 128, 256)
#: Turns of :func:`retime_legs` (leg 1, then leg 2, each turn); it stops earlier when a
#: turn changes nothing.
TIMING_TURNS = 3
#: Candidate moves the shortener checks per leg and turn (its deterministic budget).
TIMING_TRIES = 400
#: Bridge ends tried per late robot and leg (evenly over its leg-1 and leg-2 motion).
BRIDGE_POINTS = 6
#: How many of the latest robots :func:`bridge` tries to bridge at once: it doubles
#: while every one of them is bridged.
BRIDGE_COUNTS = (2, 4, 8, 16, 32, 64)
#: Verifications of a bridged path after which the robots of colliding pairs are
#: bridged too.
BRIDGE_REPAIRS = 3


def travel_through(start: np.ndarray, waypoint: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Each robot's joint travel (rad) from ``start`` through ``waypoint`` to ``goal``,
    ``(N, 2)`` each: per leg the larger of its joints' travels (both move at once)."""
    return np.abs(start - waypoint).max(axis=1) + np.abs(goal - waypoint).max(axis=1)


def _leaves(leg2: FieldOutcome) -> np.ndarray:
    """Per robot, the step of leg 2 at which it leaves its waypoint (the leg's end for
    robots leg 2 does not move)."""
    return np.where(leg2.start_step < 0, leg2.steps, leg2.start_step)


def arrivals_and_needs(leg1: FieldOutcome, leg2: FieldOutcome) -> tuple[np.ndarray, np.ndarray]:
    """Per robot, the step it arrives on its waypoint in leg 1 and the steps it moves
    in leg 2 (from leaving its waypoint to the end of the leg)."""
    arrive = last_move_step(leg1.paths, np.ones(len(leg1.robot_ids), bool))
    return arrive, leg2.steps - _leaves(leg2)


def retime_legs(model: CollisionModel, leg1: FieldOutcome, leg2: FieldOutcome, step_rad: float):
    """Both legs shortened where their sum is largest (see the module docstring).

    Each turn shortens leg 1 with every robot's leg-2 time as its lag, then leg 2
    (read from its end, where every robot sets off at once) with its leg-1 arrival as
    the lag. The goal is the slowest robot's own travel through its waypoint (both
    joints at full speed, leg 1 plus leg 2), below which nothing can go. Every accepted
    change is certified by the shortener's local check; the overlapped plan is still
    verified whole (:func:`overlap`).

    Returns
    -------
    leg1, leg2 : FieldOutcome
        The legs with their new paths (never longer in ``max(arrive + need)``).
    info : dict
        ``steps_before`` / ``steps_after`` (that maximum), ``turns``, ``tried``,
        ``accepted``.
    """
    own = travel_through(leg1.paths[0], leg1.paths[-1], leg2.paths[-1])
    goal = int(np.ceil(own.max(initial=0.0) / step_rad - 1e-9))
    cfg = ShortenConfig(max_tries=TIMING_TRIES)
    arrive, need = arrivals_and_needs(leg1, leg2)
    info = {"steps_before": int((arrive + need).max(initial=0)), "turns": 0, "tried": 0}
    info["accepted"] = 0
    for _ in range(TIMING_TURNS):
        accepted = 0
        for k in (1, 2):
            arrive, need = arrivals_and_needs(leg1, leg2)
            leg = leg1 if k == 1 else leg2
            lag = need if k == 1 else arrive
            sh = shorten(model, leg.paths, step_rad, leg.dt, cfg, lag=lag, goal_steps=goal,
                         reverse=k == 2)  # fmt: skip
            info["tried"] += sh.tried
            accepted += sh.accepted
            if sh.accepted:
                conv = np.where(leg.reached, last_move_step(sh.paths, leg.reached), -1)
                new = dataclasses.replace(leg, paths=sh.paths, convergence_step=conv)
                leg1, leg2 = (new, leg2) if k == 1 else (leg1, new)
        info["turns"] += 1
        info["accepted"] += accepted
        if not accepted:
            break
    arrive, need = arrivals_and_needs(leg1, leg2)
    info["steps_after"] = int((arrive + need).max(initial=0))
    return leg1, leg2, info


def overlapped(leg1: FieldOutcome, leg2: FieldOutcome, tau: int) -> np.ndarray:
    """Leg 2 started ``tau`` steps into leg 1: each robot leaves its waypoint when leg 2
    moves it, if it has arrived there (``tau >= earliest_overlap``)."""
    t1, t2 = leg1.steps, leg2.steps
    leave = _leaves(leg2)
    g = np.arange(max(tau + t2, t1) + 1)
    in_leg2 = (g - tau)[:, None] > leave[None, :]
    a = leg1.paths[np.minimum(g, t1)]
    b = leg2.paths[np.clip(g - tau, 0, t2)]
    return np.where(in_leg2[:, :, None], b, a)


def earliest_overlap(leg1: FieldOutcome, leg2: FieldOutcome) -> int:
    """Least offset at which every robot is on its waypoint before leg 2 moves it."""
    arrive, need = arrivals_and_needs(leg1, leg2)
    return int(np.clip((arrive + need - leg2.steps).max(initial=0), 0, leg1.steps))


def overlap(model: CollisionModel, leg1: FieldOutcome, leg2: FieldOutcome, verify_result: bool):
    """The earliest verified offset of leg 2 (of :data:`OVERLAP_DELAYS` after the
    earliest possible) and its path.

    Each leg is collision-free on its own, but a robot still folding in leg 1 and one
    already unfolding in leg 2 were never planned together: verification decides.
    Without overlap (``tau`` = the length of leg 1) the plan is the two legs one after
    the other, collision-free by construction.
    """
    t1 = leg1.steps
    if verify_result:
        first = earliest_overlap(leg1, leg2)
        for tau in sorted({first + d for d in OVERLAP_DELAYS if first + d < t1}):
            path = overlapped(leg1, leg2, int(tau))
            report = verify(model, path).to_dict()
            if report["n_collisions"] == 0:
                return int(tau), path, report
    path = overlapped(leg1, leg2, t1)
    return t1, path, (verify(model, path).to_dict() if verify_result else {})


def bridge(model: CollisionModel, leg1: FieldOutcome, leg2: FieldOutcome, tau: int, step_rad):
    """An earlier end than offset ``tau`` gives, by *bridging* the latest robots past
    their waypoints: ``(offset, path, verification)``, or None.

    A robot that goes through the fold (a repair round folds it) may travel 600 deg
    where 20 deg take it from its start to its goal, and no timing of the legs shortens
    that: its waypoint is the detour. A bridge leaves the robot's leg 1 at one of its
    samples and joins its leg 2 at a later one with a full-speed straight move (and a
    wait), skipping the waypoint. For the ``k`` latest robots leg 2 starts so early
    that the next robot sets the end, and each of the ``k`` is bridged, latest first,
    each bridge certified against its neighbours by the shortener's local check; the
    whole path is then verified, and robots of colliding pairs (a robot still folding
    beside one already unfolding: the legs were never planned together) are bridged
    too, :data:`BRIDGE_REPAIRS` times at most. ``k`` doubles (:data:`BRIDGE_COUNTS`)
    while that works, then is bisected between the last count that worked and the
    first that did not, to within an eighth (each try plans and verifies a path).
    """
    arrive, need = arrivals_and_needs(leg1, leg2)
    order = np.argsort(-(arrive + need), kind="stable")
    best = None

    def works(k) -> bool:
        """Bridge the ``k`` latest robots (keeping the path in ``best``); True on success
        or when that count would not end the plan sooner than ``tau`` anyway."""
        nonlocal best
        t = max(int(arrive[order[k]] + need[order[k]]) - leg2.steps, 0)  # the offset then
        if t >= tau:
            return True
        path = _bridged(model, leg1, leg2, (arrive, need), t, order[:k], step_rad)
        if path is not None:
            best = t, path
        return path is not None

    good, bad = 0, None
    for k in BRIDGE_COUNTS:
        if k >= len(order):
            break
        if not works(k):
            bad = k
            break
        good = k
    while bad is not None and bad - good > max(1, good // 8):  # to within 1/8
        k = (good + bad) // 2
        good, bad = (k, bad) if works(k) else (good, k)
    if best is None:
        return None
    report = verify(model, best[1]).to_dict()  # the whole path, the plan's certificate
    return (*best, report) if report["n_collisions"] == 0 else None


def _bridged(model, leg1, leg2, arrive_need, tau, robots, step_rad):
    """The path at offset ``tau`` with ``robots`` bridged (latest first) and then the
    robots of colliding pairs, verified where the legs overlap; or None.
    ``arrive_need`` is :func:`arrivals_and_needs` of the legs."""
    t2 = leg2.steps
    path = overlapped(leg1, leg2, tau)[: tau + t2 + 1]  # a new array: written in place
    arrive, need = arrive_need
    check = LocalCheck(model, path)
    done = np.zeros(len(arrive), bool)

    def one(i) -> bool:
        for a, column in _bridges(leg1.paths[:, i], leg2.paths[:, i], tau, arrive[i],
                                  t2 - need[i], step_rad):  # fmt: skip
            if check.ok(i, a + 1, column):
                path[a + 1 :, i] = column
                done[i] = True
                return True
        return False

    late = arrive > tau + t2 - need
    if not all(one(int(i)) for i in robots if late[i]):
        return None
    # only while a robot is still in leg 1 and another already in leg 2 can a pair
    # meet in a state the legs never had: from the offset until the last robot left
    # unbridged arrives (bridged robots are certified over the whole path)
    window = slice(tau, max(int(arrive[~late].max(initial=0)), tau) + 1)
    index = {int(r): k for k, r in enumerate(model.arrays.ids)}
    for _ in range(BRIDGE_REPAIRS + 1):
        report = verify(model, path[window])
        if report.ok:
            return path
        for c in report.collisions:
            pair = [index[c.robot]] + ([index[c.other]] if c.kind == "robot-robot" else [])
            if any(done[pair]):
                return None  # a bridged robot's pair: its certificate says otherwise
            pair.sort(key=lambda r: -(arrive[r] + need[r]))
            if not any(one(r) for r in pair):
                return None
    return None


def _bridges(p1, p2, tau, arrive, leave, step):
    """Robot columns from sample ``a + 1`` on: its leg 1 up to ``a``, a straight move
    to its leg-2 sample ``b`` (waiting before or after it), its leg 2 from ``b``;
    the least change first (the shortest part of the plan skipped)."""
    t2 = len(p2) - 1
    # robot i follows leg 1 up to sample a only while leg 2 has not moved it yet
    last = min(arrive, len(p1) - 1, tau + leave)
    starts = np.unique(np.linspace(0, last, BRIDGE_POINTS).astype(int))
    ends = np.unique(np.linspace(leave, t2, BRIDGE_POINTS).astype(int))
    cands = sorted((b - a, int(a), int(b)) for a in starts for b in ends)
    for _, a, b in cands:
        for indep in (True, False):
            mid = straight(p1[a], p2[b], step, indep)
            wait = tau + b - a - len(mid)
            if wait < 0:
                continue
            tail = p2[b + 1 :]
            for before in (False, True):
                hold = np.repeat((p1[a] if before else p2[b])[None], wait, axis=0)
                parts = (hold, mid, tail) if before else (mid, hold, tail)
                yield a, np.concatenate(parts)
