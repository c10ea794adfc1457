"""Shorter motion: re-time and shortcut a dense plan, every change checked for collisions.

The planner's dense path moves every joint at most ``step`` per step, but it takes
detours (the beta arm retracts before alpha swings, escape manoeuvres) and, in the
reverse direction, every robot ends at the last step. The motion time is set by
the few robots that finish last. :func:`shorten` works on those robots only:

1. It looks at the plan in the time direction in which the robots start together
   and finish one by one (a reverse plan played backwards ends together, so it is
   read from the end), and drops steps in which no robot moves.
2. For each robot that finishes after the goal horizon (the lower bound, rounded
   up to a whole step), latest first, it tries a direct move (:mod:`.profiles`);
   then, for the latest robot only (it sets the motion time) until it cannot be
   made earlier: moves along its simplified path (:mod:`.polyline`), its blocking
   neighbours moved aside, and replacements of its own motion: *direct tails*
   (follow the plan to sample ``a``, then a straight joint-space line at full joint
   speed to the end) and *window shortcuts* (a straight line at full speed between
   samples ``a < b`` of its path, the rest of its path moved earlier by the time
   saved). Waits and slow steps inside a replaced part vanish; last, a group move:
   a shorter lag with the blocking neighbour held back (:mod:`.group`). A wait that
   every late robot shares at the start (a plan made in phases) is taken out first.
3. A change is kept only when :class:`~astrobot_mnf.trajectories.localcheck.LocalCheck`
   certifies every pair of that robot collision-free over the changed samples and
   between them; a neighbour is changed only to get it out of the way (and put back
   when that did not help).

With ``lag`` a robot's finish counts ``lag`` steps later (a plan in parts: the time a
robot still needs after this part), and the search works on the latest weighted finish;
the direct field-to-field plan re-times its two legs so (``coordination.direct_timing``).

All motion stays on the plan's time grid (``dt`` per step, at most ``step`` per joint
per step), so joint speeds stay within the limit and the result is a sampled field
that :func:`astrobot_mnf.collision.verify` reads directly. The result is never
longer than the input.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from astrobot_mnf import seeds
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.errors import InputError
from astrobot_mnf.trajectories.group import place_with_held_neighbour, start_waiting_earlier
from astrobot_mnf.trajectories.localcheck import LocalCheck
from astrobot_mnf.trajectories.polyline import straight
from astrobot_mnf.trajectories.profiles import place_direct, place_polyline_tail
from astrobot_mnf.trajectories.timing import abs_steps, moving_steps
from astrobot_mnf.validation import integer, positive


@dataclass(frozen=True)
class ShortenConfig:
    """Settings of :func:`shorten`.

    Attributes
    ----------
    tail_every : int
        Direct tails are tried from every ``tail_every``-th sample of a robot's path.
    windows : int
        Random window shortcuts tried per robot and pass.
    margin_mm : float
        Clearance every accepted change keeps from every neighbour (mm).
    max_tries : int
        Budget of the search in candidate moves checked (deterministic: the same
        field gets the same result on any machine); the best field so far is kept.
    budget_s : float
        Wall-time limit of the search, a safety net for huge fields (the result then
        depends on the machine's speed).
    seed : int
        Seeds the choice of windows.
    slack : float
        A robot finishing within ``(1 + slack)`` times the goal horizon counts as on
        time: the search spends no effort on it.
    """

    tail_every: int = 6
    windows: int = 40
    margin_mm: float = 0.0
    max_tries: int = 400
    budget_s: float = 20.0
    seed: int = 0
    slack: float = 0.02

    def __post_init__(self):
        integer("tail_every", self.tail_every, 1)
        integer("windows", self.windows, 0)
        integer("seed", self.seed, 0)
        integer("max_tries", self.max_tries, 0)
        positive("margin_mm", self.margin_mm, strict=False)
        positive("budget_s", self.budget_s)
        positive("slack", self.slack, strict=False)


@dataclass
class Shortened:
    """Result of :func:`shorten`: the field on the plan's grid and what the search did."""

    paths: np.ndarray  #: (K, N, 2) rad, sample k at time k * dt
    dt: float
    steps_before: int
    steps_after: int
    goal_steps: int  #: the lower bound in whole steps
    tried: int
    accepted: int
    late_robots: int  #: robots still finishing after the goal horizon
    wall_s: float

    def to_dict(self) -> dict:
        """JSON-ready summary of the search (no arrays)."""
        keys = ("steps_before", "steps_after", "goal_steps", "tried", "accepted", "late_robots")
        return {**{k: int(getattr(self, k)) for k in keys}, "wall_s": float(self.wall_s)}


def parked_field(model: CollisionModel, paths) -> np.ndarray:
    """``paths`` (float) with offline robots at their parked angles; no copy when every
    robot is online or the offline ones are parked already (a 5000-robot field is 30 MB
    per copy)."""
    p = np.asarray(paths, dtype=float)
    off = ~model.online
    if not off.any() or (p[:, off] == model.arrays.parked[off]).all():
        return p
    return np.where(model.online[None, :, None], p, model.arrays.parked[None])


def finish_steps(traj: np.ndarray) -> np.ndarray:
    """Per robot, the first sample after which it no longer moves."""
    moving = moving_steps(traj)  # (K-1, N)
    if not len(moving):  # a single sample: nothing moves
        return np.zeros(traj.shape[1], dtype=int)
    last = len(moving) - 1 - np.argmax(moving[::-1], axis=0)
    return np.where(moving.any(axis=0), last + 1, 0)


def _view(traj: np.ndarray, reverse: bool | None = None) -> tuple[np.ndarray, bool]:
    """The time direction in which robots start together (or the one ``reverse``
    names); common waits dropped."""
    moving = moving_steps(traj)
    if not moving.any():
        return traj[:1].copy(), False
    lead = np.argmax(moving, axis=0)[moving.any(axis=0)]
    trail = (len(moving) - 1 - np.argmax(moving[::-1], axis=0))[moving.any(axis=0)]
    flip = lead.sum() > (len(moving) - 1 - trail).sum() if reverse is None else reverse
    view = traj[::-1] if flip else traj
    keep = np.r_[True, moving_steps(view).any(axis=1)]
    return np.ascontiguousarray(view[keep], dtype=float), bool(flip)


def shorten(
    model: CollisionModel,
    paths,
    step_rad: float,
    dt: float,
    config: ShortenConfig | None = None,
    *,
    lag=None,
    goal_steps: int | None = None,
    reverse: bool | None = None,
) -> Shortened:
    """Re-time and shortcut a dense collision-free plan (see the module docstring).

    Parameters
    ----------
    model : CollisionModel
        The collision model the plan was made (and verified) with.
    paths : array_like, shape (T+1, N, 2)
        Dense plan (rad), at most ``step_rad`` per joint per step.
    step_rad : float
        Largest joint move per step (rad).
    dt : float
        Seconds per step.
    config : ShortenConfig, optional
    lag : array_like of int, shape (N,), optional
        Steps each robot still needs after this plan (>= 0): the search minimises the
        latest ``finish + lag`` (read in the view's time direction). Default: none.
    goal_steps : int, optional
        The goal horizon of ``finish + lag`` in steps; default: the largest joint
        travel of any robot over the plan (the lower bound), rounded up.
    reverse : bool, optional
        Read the plan from its end (True) or its start (False); default: the
        direction in which the robots start together.

    Returns
    -------
    Shortened
    """
    cfg = config or ShortenConfig()
    positive("step_rad", step_rad)
    positive("dt", dt)
    p = np.asarray(paths, dtype=float)
    if p.ndim != 3 or p.shape[1:] != (model.n_robots, 2) or len(p) < 1:
        raise InputError(f"paths: expected shape (T+1, {model.n_robots}, 2), got {p.shape}")
    if abs_steps(p).max(initial=0.0) > step_rad * (1 + 1e-9):
        raise InputError("paths: a joint moves more than step_rad in one step")
    t0 = time.perf_counter()
    lags = np.zeros(model.n_robots, dtype=int) if lag is None else np.asarray(lag)
    if lags.shape != (model.n_robots,) or lags.dtype.kind not in "iu" or (lags < 0).any():
        raise InputError(f"lag: expected {model.n_robots} integers >= 0 (steps)")
    p = parked_field(model, p)
    view, flip = _view(p, reverse)
    travel = np.abs(view[-1] - view[0]).max(axis=1)
    goal = int(np.ceil(travel.max(initial=0.0) / step_rad - 1e-9))
    if goal_steps is not None:
        integer("goal_steps", goal_steps, 0)
        goal = goal_steps
    search = _Search(model, view, step_rad, goal, cfg, t0, lags)
    search.run()
    out = view[: max(int(finish_steps(view).max(initial=0)), 0) + 1]
    out = out[::-1] if flip else out
    late = int((finish_steps(view) + lags > goal).sum())
    return Shortened(
        np.ascontiguousarray(out),
        dt,
        len(p) - 1,
        len(out) - 1,
        goal,
        search.tried,
        search.accepted,
        late,
        time.perf_counter() - t0,
    )


class _Search:
    """The per-robot shortcut search on a view whose robots start together."""

    def __init__(self, model, view, step, goal, cfg: ShortenConfig, t0: float, lag):
        self.view, self.step, self.goal, self.cfg, self.t0 = view, step, goal, cfg, t0
        self.lag = lag
        self.check = LocalCheck(model, view, cfg.margin_mm)
        self.rng = seeds.generator(cfg.seed)
        self.online = model.online
        self.tried = self.accepted = 0
        self.version = np.zeros(view.shape[1], dtype=int)  # accepted changes per robot
        self._failed: dict[tuple, tuple] = {}

    def out_of_time(self) -> bool:
        """The search's budget is spent (tries, or the wall-time safety net)."""
        if self.tried >= self.cfg.max_tries:
            return True
        return time.perf_counter() - self.t0 > self.cfg.budget_s

    def run(self) -> None:
        """Work on the robot that sets the motion time (the latest), until it is on
        time, cannot be made earlier, or the budget is spent. A wait that every late
        robot shares at the start goes first (:func:`.group.start_waiting_earlier`);
        every late robot then gets a direct move, latest first (cheap, and they pay
        most); then only the latest robot gets every repair: the budget goes where the
        motion time is set."""
        f = self.weighted()
        ok = int(np.ceil(self.goal * (1 + self.cfg.slack)))
        if start_waiting_earlier(self, self.online & (f > ok)):
            f = self.weighted()
        for i in np.argsort(-f, kind="stable"):
            if f[i] <= ok or self.out_of_time():
                break
            if self.online[i]:
                place_direct(self, int(i))
        while not self.out_of_time():
            f = self.weighted()
            i = int(np.argmax(np.where(self.online, f, -1)))
            if f[i] <= ok:
                return
            self.improve(i)
            if self.finish(i) + self.lag[i] >= f[i]:
                return  # the last robot stays last: no other change shortens the motion

    def weighted(self) -> np.ndarray:
        """Per robot, its finish plus its lag: what the search minimises the latest of."""
        return finish_steps(self.view) + self.lag

    def goal_of(self, i: int) -> int:
        """Robot ``i``'s own goal horizon: the goal less its lag."""
        return self.goal - int(self.lag[i])

    def write(self, i: int, start: int, column: np.ndarray) -> None:
        """Robot ``i`` follows ``column`` from sample ``start`` on (already certified)."""
        self.view[start:, i] = column
        self.version[i] += 1

    def _key(self, i: int, own: bool) -> tuple:
        # a move from the start to the end depends on the neighbours' motion only
        key = self.version[self.check.partners(i)].tolist()
        return tuple([*key, int(self.version[i])] if own else key)

    def unchanged(self, what: str, i: int, own: bool = False) -> bool:
        """Whether ``what`` failed for robot ``i`` with its neighbourhood (and, with
        ``own``, its own motion) as it is now."""
        return self._failed.get((what, i)) == self._key(i, own)

    def failed(self, what: str, i: int, own: bool = False) -> None:
        """Remember that ``what`` failed for robot ``i`` in its present neighbourhood."""
        self._failed[(what, i)] = self._key(i, own)

    def _try(self, i: int, start: int, column: np.ndarray) -> bool:
        self.tried += 1
        if self.check.ok(i, start, column):
            self.write(i, start, column)
            self.accepted += 1
            return True
        return False

    def _column(self, i, head_end: int, middle: np.ndarray, rest_from: int, f: int):
        """New samples of robot ``i`` from ``head_end + 1`` to the end: ``middle``, then
        its old path from ``rest_from`` (moved earlier), then holding the last pose."""
        r = self.view[:, i]
        K = len(r)
        col = np.concatenate([middle, r[rest_from + 1 : f + 1]])
        if len(col) > K - head_end - 1:
            return None
        pad = np.repeat(r[f : f + 1], K - head_end - 1 - len(col), axis=0)
        return np.concatenate([col, pad])

    def improve(self, i: int) -> None:
        """Make late robot ``i`` earlier, stopping at the first gain: a direct move or
        one along its simplified path (:func:`.profiles.place_direct`), else its own
        tails and windows; else its neighbours' tails, and all of it again; else, last,
        a group move: a shorter direct lag with a blocking neighbour held back
        (:func:`.group.place_with_held_neighbour`)."""
        before = self.finish(i)
        if self._own(i) or self.finish(i) < before:
            return
        # blocked: bring its neighbours to their end sooner (in this view every robot
        # ends folded or parked, so a neighbour that gets there earlier frees room)
        for j in self.check.partners(i):
            if self.out_of_time():
                return
            if self.online[j]:
                self._tails(int(j))
        if not self._own(i) and self.finish(i) >= before:
            place_with_held_neighbour(self, i)

    def _own(self, i: int) -> bool:
        """Robot ``i``'s own repairs, cheapest first; True on a gain."""
        before = self.finish(i)
        if place_direct(self, i) or place_polyline_tail(self, i) or self._tails(i):
            return True
        self._windows(i)
        return self.finish(i) < before

    @staticmethod
    def finish_of(column: np.ndarray) -> int:
        """The finish step of one robot column (samples from 1 on)."""
        return int(finish_steps(column[:, None])[0]) + 1

    def finish(self, i: int) -> int:
        return int(finish_steps(self.view[:, i : i + 1])[0])

    def _tails(self, i: int) -> bool:
        """Direct tails of robot ``i``: the smallest change that meets the goal first,
        then the largest gain. True when one was accepted."""
        f, goal = self.finish(i), self.goal_of(i)
        r = self.view[:, i]
        cands = []
        for a in range(0, f, self.cfg.tail_every):
            for indep in (True, False):
                mid = straight(r[a], r[f], self.step, indep)
                if a + len(mid) < f:
                    cands.append((a + len(mid) > goal, a + len(mid), -a, a, mid))
        # meeting the goal: latest start (least change) first; otherwise: earliest finish
        cands.sort(key=lambda c: (c[0], c[2] if not c[0] else c[1]))
        for *_, a, mid in cands:
            if self.out_of_time():
                return False
            col = self._column(i, a, mid, f, f)
            if col is not None and self._try(i, a + 1, col):
                return True
        return False

    def _windows(self, i: int) -> None:
        for _ in range(self.cfg.windows):
            f = int(finish_steps(self.view[:, i : i + 1])[0])
            if f <= self.goal_of(i) or f < 3 or self.out_of_time():
                return
            r = self.view[:, i]
            a, b = sorted(self.rng.choice(f + 1, size=2, replace=False).tolist())
            mid = straight(r[a], r[b], self.step, bool(self.rng.integers(2)))
            if len(mid) >= b - a:
                continue  # saves nothing
            col = self._column(i, a, mid, b, f)
            if col is not None:
                self._try(i, a + 1, col)
