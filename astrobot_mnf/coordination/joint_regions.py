"""Forbidden joint regions in the descent: the guard's limit and the slide around them.

A robot's forbidden regions (:mod:`astrobot_mnf.layout.regions`) are convex sets of
``(alpha, beta)``, and every move the guard can execute is a straight segment in joint
space from ``q_old``: ``q_old + (fa da, fb db)`` for the fallback fractions ``(fa, fb)``
of :data:`~astrobot_mnf.coordination.guard.FALLBACKS`. Those segments lie on three
rays: the proposed move ``(da, db)``, its beta part ``(0, db)`` and its alpha part
``(da, 0)``, each at most full length. :meth:`RegionLimit.clip` shortens the proposed
move, before the guard sees it, until it stays a margin away from every region (exact
clipping of a segment against half-planes): every fallback along the move is then safe.
A robot for which the guard picked a beta-only or alpha-only fallback that does come
near a region (:meth:`RegionLimit.entered`) is made *careful* and the step is guarded
again: a careful robot's move is shortened until all three rays stay out, so whatever
fallback it gets is safe (``MotionGuard`` loops until no robot is caught; each robot is
made careful once, and usually no robot is). Clipping the three rays of every robot
from the start would be simpler but stops a robot that slides along a slanted face,
whose beta or alpha part alone points into the region. The regions need nothing from
the collision guard's kernels (numpy or compiled) and cost nothing to robots without
one.

A descent that only stops at a region's boundary stalls there when its goal lies
behind the region; :meth:`RegionLimit.slide` turns a move that would enter a region
within one step along the face it would cross, at full joint speed and in one sense
kept until the robot's own move no longer heads into the region, so the robot goes
around it (one planning run keeps one :class:`RegionLimit` for that state).
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.layout.regions import RegionTable

#: Distance (rad, along a face's normal) the guard keeps from every forbidden region.
MARGIN = 1e-6
#: Turned steps after which a sliding robot that got nowhere turns back.
HOLD_STEPS = 8
#: The three rays every fallback move lies on: the move, its beta part, its alpha part.
RAYS = np.array([(1.0, 1.0), (0.0, 1.0), (1.0, 0.0)])


class RegionLimit:
    """The forbidden regions of one layout, as the descent and the guard use them.

    Parameters
    ----------
    table : RegionTable
        The layout's regions (``Layout.joint_regions``), not empty.
    margin : float
        Distance (rad) kept from every region (a quarter of the current distance when
        a robot stands closer).
    """

    def __init__(self, table: RegionTable, margin: float = MARGIN):
        self.table, self.margin = table, float(margin)
        self.sense: np.ndarray | None = None  # per robot: the sense it slides in, 0: none
        self.anchor = np.zeros((0, 2))  # where each sliding robot last took stock
        self.count = np.zeros(0, int)  # turned steps since then

    @classmethod
    def of(cls, model: CollisionModel) -> RegionLimit | None:
        """The limit of ``model``'s layout, or ``None`` when no robot has a region."""
        table = model.layout.joint_regions
        return cls(table) if len(table) else None

    def clip(self, q_old, q_prop, moving, careful=None) -> np.ndarray:
        """``q_prop`` with every move shortened to stay out of the regions (see module).

        Parameters
        ----------
        q_old, q_prop : ndarray, shape (N, 2)
            Current configuration and proposed one (rad). A region that already
            holds a robot's ``q_old`` (a start this planner did not make) does not
            hold it back: it may move out.
        moving : ndarray of bool, shape (N,)
        careful : ndarray of bool, shape (N,), optional
            Robots whose beta-only and alpha-only parts of the move must stay out too
            (every fallback of the guard safe); the others only along their move.

        Returns
        -------
        ndarray, shape (N, 2)
            ``q_old + t (q_prop - q_old)`` with ``t`` in [0, 1] per robot.
        """
        tb = self.table
        step = q_prop - q_old
        depth = tb.depth(q_old)
        if not self._near(depth, step, self.margin).any():
            return q_prop  # no move comes within reach of a region: the usual step
        grow = np.minimum(self.margin, 0.25 * np.maximum(depth, 0.0))
        # a robot that starts inside a region (never by this planner) may leave it;
        # the axis rays count for careful robots only
        outside = depth >= 0
        axes = outside & careful[tb.robot] if careful is not None else np.zeros_like(outside)
        use = (outside, axes, axes)
        t = np.ones(len(q_old))
        for ray, on in zip(RAYS, use, strict=True):  # each vectorized over every region
            hit = tb.entry(q_old, q_old + ray * step, grow)
            np.minimum.at(t, tb.robot, np.where(on, hit, np.inf))
        t = np.where(moving, t, 1.0)
        out = np.where((t < 1.0)[:, None], q_old + t[:, None] * step, q_prop)
        # the segments the guard will see, checked without a margin: rounding cannot
        # put a move inside, and a robot for which it would stands still
        clipped, bad = out - q_old, np.zeros(len(q_old), bool)
        for ray, on in zip(RAYS, use, strict=True):
            bad[tb.robot[np.isfinite(tb.entry(q_old, q_old + ray * clipped)) & on]] = True
        return np.where(bad[:, None], q_old, out)

    def entered(self, q_old: np.ndarray, q_new: np.ndarray) -> np.ndarray:
        """Robots whose move ``q_old -> q_new`` comes within half the margin of a region
        that does not hold ``q_old``: ``(N,)`` bool."""
        tb = self.table
        depth = tb.depth(q_old)
        out = np.zeros(len(q_old), bool)
        near = self._near(depth, q_new - q_old, self.margin)
        if near.any():
            grow = np.minimum(0.5 * self.margin, 0.125 * np.maximum(depth, 0.0))
            hit = np.isfinite(tb.entry(q_old, q_new, grow)) & (depth >= 0) & near
            out[tb.robot[hit]] = True
        return out

    def slide(self, q, prop, goals, step_max, moving, lower, upper) -> np.ndarray:
        """Moves that would enter a region within one step, turned along its face.

        A robot that meets a region follows its boundary in one sense (the sense of
        its first turned move along the face), around the region, until its own move
        no longer heads into it; the sense is then forgotten. Reversing the sense at
        every step, as the sign of a small tangential part of the descent would,
        leaves a robot dithering on a face. A robot that a joint limit stops, or that
        got less than one step away in :data:`HOLD_STEPS` turned steps (a neighbour or
        an obstacle along the face held it back), turns back.

        Parameters
        ----------
        q, prop, goals : ndarray, shape (N, 2)
            Configuration, proposed configuration and goals (rad).
        step_max : float
            Largest joint move per step (rad): how close to a region a move turns.
        moving : ndarray of bool, shape (N,)
        lower, upper : ndarray, shape (N, 2)
            Joint limits (rad); the turned move is clipped to them.

        Returns
        -------
        ndarray, shape (N, 2)
            ``prop``, with the moves of robots heading into a region replaced. Robots
            within one step of their goal keep their move (it steps onto the goal).
        """
        tb = self.table
        if self.sense is None:
            self.sense, self.anchor, self.count = np.zeros(len(q)), q.copy(), np.zeros(len(q), int)
        step = prop - q
        if not self._near(tb.depth(q), step, step_max).any():
            self.sense[:] = 0.0
            return prop
        hit = tb.entry(q, prop, step_max)
        near_goal = np.abs(goals - q).max(axis=1) <= step_max
        hit = np.where(moving[tb.robot] & ~near_goal[tb.robot], hit, np.inf)
        heading = np.zeros(len(q), bool)
        heading[tb.robot[np.isfinite(hit)]] = True
        self.sense[~heading] = 0.0
        if not heading.any():
            return prop
        # one region per robot: the one the move would reach first, and the face it
        # would cross there (the most violated one at the entry point)
        order = np.lexsort((hit, tb.robot))
        first = order[np.unique(tb.robot[order], return_index=True)[1]]
        first = first[np.isfinite(hit[first])]
        rob = tb.robot[first]
        s = step[rob]
        at = q.copy()
        at[rob] = q[rob] + hit[first][:, None] * s
        normal = self._face(at)[first]
        tangent = np.stack([-normal[:, 1], normal[:, 0]], axis=1)  # counter-clockwise
        along = tangent[:, 0] * s[:, 0] + tangent[:, 1] * s[:, 1]
        new = self.sense[rob] == 0
        self.sense[rob] = np.where(new, np.where(along < 0, -1.0, 1.0), self.sense[rob])
        self.anchor[rob[new]] = q[rob[new]]
        self.count[rob] = np.where(new, 0, self.count[rob] + 1)
        # every HOLD_STEPS turned steps: a robot that did not get one step away from
        # where it was (a neighbour or an obstacle along the face held it back) turns
        # back, since the other way round may be free
        due = rob[self.count[rob] >= HOLD_STEPS]
        held = due[np.abs(q[due] - self.anchor[due]).max(axis=1) < step_max]
        self.sense[held] *= -1.0
        self.anchor[due], self.count[due] = q[due], 0
        size = np.abs(s).max(axis=1) / np.abs(tangent).max(axis=1)
        move = (self.sense[rob] * size)[:, None] * tangent
        turned = np.clip(q[rob] + move, lower[rob], upper[rob])
        blocked = np.all(turned == q[rob], axis=1)
        self.sense[rob[blocked]] *= -1.0  # a joint limit: go around the other way
        out = prop.copy()
        out[rob] = turned
        return out

    def _near(self, depth: np.ndarray, step: np.ndarray, grow: float) -> np.ndarray:
        """Regions a move ``step`` could bring within ``grow`` of (a cheap screen).

        Every residual ``n . q - c`` changes by at most the move's length (unit
        normals), so a move from a point at depth ``d`` reaches the region grown by
        ``grow`` only if ``d < |step| + grow``.
        """
        s = step[self.table.robot]
        return depth < np.sqrt(s[:, 0] * s[:, 0] + s[:, 1] * s[:, 1]) + grow

    def _face(self, q: np.ndarray) -> np.ndarray:
        """Per region, the unit normal of its face with the largest residual at ``q``."""
        tb = self.table
        p, at = tb.planes, q[tb.plane_robot]
        res = p[:, 0] * at[:, 0] + p[:, 1] * at[:, 1] - p[:, 2]
        top = np.maximum.reduceat(res, tb.start)
        rows = np.where(res == top[tb.owner], np.arange(len(res)), len(res))
        return tb.planes[np.minimum.reduceat(rows, tb.start), :2]
