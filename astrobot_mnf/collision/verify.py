"""Certify a sampled trajectory collision-free, between samples included.

Motion between samples is linear joint interpolation. For robot ``i`` moving by
``(da, db)`` over an interval, every point of its capsules travels a path no longer
than ``B_i = |da| * R_alpha_i + |db| * R_beta_i``, where ``R_alpha`` is the largest
distance of a capsule surface point from the base and ``R_beta`` from the elbow
(the point's speed is at most ``|alpha'| |p - base| + |beta'| |p - elbow|``).
Clearance is 1-Lipschitz in each body's displacement, so over an interval of
pair bound ``B = B_i + B_j`` (``B_i`` for an obstacle or the boundary) with end
clearances ``c0, c1``::

    min clearance >= (c0 + c1 - B) / 2

An interval with ``c0 + c1 > B`` is therefore certified free. Otherwise it is
bisected: FCL measures the midpoint, each half has half the bound, and the
recursion stops at a collision (clearance < 0), at a certificate, or when the
bound ``B`` of a piece falls below ``min_bound`` mm, in which case the pair is
reported as a contact (conservative: not certified means collision).

Screening streams over coarse intervals of ``stride`` samples: it keeps the
clearances of every pair at the two ends of one interval and, for the pairs the
interval does not certify, at the samples inside it; nothing of size
``(T, pairs)`` or ``(T, N)`` is ever allocated, and the trajectory is not copied.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np

from astrobot_mnf.collision.kinds import JOINT_REGION, PAIR_KINDS, RF, RR, PairKind, kinds_of
from astrobot_mnf.collision.model import CollisionModel
from astrobot_mnf.collision.pairs import pair_clearances
from astrobot_mnf.errors import InputError

#: Numpy clearances within this margin (mm) of a decision are re-measured with FCL.
#: The numpy kernel agrees with FCL to 1e-9 mm (tests), far inside this margin.
SCREEN_TOL = 1e-6


class Collision(NamedTuple):
    """First collision of one pair."""

    step: int  #: sample index at or just before the contact
    kind: str  #: 'robot-robot', 'robot-obstacle', 'boundary' or 'joint-region'
    robot: int  #: robot id
    #: other robot id, obstacle id, None for the boundary, the region's number for a region
    other: int | None
    #: clearance (mm) where the collision was detected (< 0 or contact); 0 for a region
    clearance: float
    time: float  #: fractional step of the detection (``step <= time < step + 1``)


@dataclass
class VerifyReport:
    """Outcome of :func:`verify`.

    ``ok`` is a certificate: no pair has clearance below zero at any time of the
    linearly interpolated trajectory. ``collisions`` lists the first collision of
    each colliding pair, in time order.
    """

    ok: bool
    n_collisions: int
    collisions: list[Collision] = field(default_factory=list)
    min_clearance: float = float("inf")
    n_checks: int = 0
    n_steps: int = 0
    n_pairs: int = 0

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        d = asdict(self)
        d["collisions"] = [c._asdict() for c in self.collisions]
        return d


def _validate(model: CollisionModel, trajectory) -> np.ndarray:
    """The trajectory as an array (no copy of a float array), shape and finiteness checked."""
    traj = np.asarray(trajectory)
    if not np.issubdtype(traj.dtype, np.floating):
        traj = traj.astype(float)
    if traj.ndim != 3 or traj.shape[1:] != (model.n_robots, 2) or len(traj) == 0:
        raise InputError(
            f"trajectory: expected shape (T, {model.n_robots}, 2) with T >= 1 "
            f"(per-step alpha, beta in rad), got {traj.shape}"
        )
    chunk = max(1, 2**20 // max(traj[0].size, 1))  # bounded temporaries
    for t in range(0, len(traj), chunk):
        if not np.isfinite(traj[t : t + chunk]).all():
            raise InputError("trajectory: contains non-finite angles")
    return traj


class _Kind:
    """One kind of pair: name, robot columns, and which pairs already collided."""

    def __init__(self, kind: PairKind, model: CollisionModel):
        self.kind, self.name = kind, kind.name
        self.ri, self.rj = kind.robots(model)
        self.done = np.zeros(len(self.ri), dtype=bool)

    def bound(self, rb: np.ndarray, cols=slice(None)) -> np.ndarray:
        """Pair motion bounds from per-robot bounds ``rb`` (..., N), pair rows ``cols``."""
        b = rb[..., self.ri[cols]]
        return b + rb[..., self.rj[cols]] if self.rj is not None else b


def _kinds(model: CollisionModel, boundary: bool) -> list[_Kind]:
    return [_Kind(k, model) for k in kinds_of(model, boundary)]


def verify(
    model: CollisionModel,
    trajectory,
    *,
    min_bound: float = 1e-7,
    boundary: bool = True,
    stride: int = 8,
) -> VerifyReport:
    """Check a trajectory with FCL at every sample and, provably, between samples.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout.
    trajectory : array_like, shape (T, N, 2)
        Angles ``(alpha, beta)`` (rad) of every robot at every step; offline robots
        are taken at their parked angles. A float array (float32 included) is read
        in place, never copied.
    min_bound : float
        Bisection stops when an interval piece's motion bound ``B`` (mm) is below
        this; an uncertified piece is then reported as a contact.
    boundary : bool
        Also check the field boundary (when the layout has one).
    stride : int
        Coarse screening stride (samples); 1 screens every sample of every pair.

    Returns
    -------
    VerifyReport

    Notes
    -----
    Screening is coarse to fine: every pair is measured every ``stride`` samples,
    and a coarse interval whose summed motion bound certifies it, by the bound in
    the module docstring, is free at every time inside it. The pairs of the other
    coarse intervals are measured at every sample. ``min_clearance`` is the
    smallest clearance among the measured samples. FCL then measures
    every sample clearance below ``SCREEN_TOL`` and every interval whose screened
    bound ``(c0 + c1 - B) / 2`` is not above ``SCREEN_TOL``, so the decisions rest
    on FCL. The between-sample guarantee is the bound in the module docstring.
    Screening uses :func:`~astrobot_mnf.collision.pairs.pair_clearances` (the
    compiled kernel where available) one interval at a time.
    """
    traj = _validate(model, trajectory)
    if not (isinstance(stride, int) and stride >= 1):
        raise InputError(f"stride: must be an integer >= 1, got {stride!r}")
    T = len(traj)
    kinds = _kinds(model, boundary)
    scr = _Screen(model, traj, kinds)
    checker = _Checker(model, traj)
    collisions: list[Collision] = []
    coarse = np.arange(0, T, stride)  # every stride-th sample, and the last
    if coarse[-1] != T - 1:
        coarse = np.append(coarse, T - 1)
    c0 = scr.sample(scr.prepared(0, 0)[0])
    min_c = _min(c0)
    for t0, t1 in zip(coarse[:-1].tolist(), coarse[1:].tolist(), strict=True):
        block = scr.prepared(t0, t1)  # (t1 - t0 + 1, N, 2): one coarse interval
        rb = scr.robot_bounds(block)  # (t1 - t0, N) per-step motion bound of each robot
        c1 = scr.sample(block[-1])
        need = [
            np.flatnonzero((a + b - k.bound(rb.sum(0))) / 2 <= SCREEN_TOL)
            for k, a, b in zip(kinds, c0, c1, strict=True)
        ]
        fine = scr.fine(block, need, c0, c1)  # per kind (t1 - t0 + 1, len(need))
        min_c = min(min_c, _min(c1), _min(fine))
        for k, ck, nk, fk in zip(kinds, c0, need, fine, strict=True):
            _check_interval(checker, k, t0, ck, nk, fk, k.bound(rb, nk), min_bound, collisions)
        c0 = c1
    for k, ck in zip(kinds, c0, strict=True):  # the last sample
        for p in np.flatnonzero((ck < SCREEN_TOL) & ~k.done).tolist():
            _record(
                checker.pair(k.name, p, T - 1, [True], [False], [0.0], min_bound), k, p, collisions
            )
    min_c = min(min_c, checker.min_seen)
    collisions = [_collision(model, k, p, hit) for k, p, hit in collisions]
    collisions += _region_entries(model, traj)
    collisions.sort(key=lambda c: (c.time, c.kind, c.robot))
    return VerifyReport(
        ok=not collisions,
        n_collisions=len(collisions),
        collisions=collisions,
        min_clearance=min_c,
        n_checks=checker.n_checks,
        n_steps=T,
        n_pairs=sum(len(k.ri) for k in kinds),
    )


def _region_entries(model: CollisionModel, traj: np.ndarray) -> list[Collision]:
    """The first entry of every robot into each of its forbidden joint regions.

    Exact for the linear joint interpolation between samples (segment clipping,
    :meth:`~astrobot_mnf.layout.regions.RegionTable.entry`); a region has no clearance.
    """
    tb = model.layout.joint_regions
    if not len(tb):
        return []
    found: dict[int, float] = {}
    chunk = max(1, 2**18 // len(tb.planes))
    for t0 in range(0, max(len(traj) - 1, 1), chunk):
        block = np.where(
            model.online[None, :, None], traj[t0 : t0 + chunk + 1], model.arrays.parked[None]
        )
        if len(block) == 1:
            hit = np.where(tb.inside(block[0]), 0.0, np.inf)[None]
        else:
            hit = tb.entry(block[:-1], block[1:])  # (steps, regions)
        for r in np.flatnonzero(np.isfinite(hit).any(axis=0)).tolist():
            if r not in found:
                s = int(np.argmax(np.isfinite(hit[:, r])))
                found[r] = t0 + s + float(hit[s, r])
    ids = model.arrays.ids
    return [
        Collision(int(t), JOINT_REGION, int(ids[tb.robot[r]]), int(tb.number[r]), 0.0, t)
        for r, t in found.items()
    ]


def _min(arrays) -> float:
    return min((float(a.min()) for a in arrays if a.size), default=float("inf"))


def _check_interval(checker, kind, t0, c0, need, fine, b, min_bound, out) -> None:
    """FCL-check the flagged cells of one kind in one coarse interval, pairs in order.

    Flags as in the module docstring: sample ``t`` when its clearance is below
    ``SCREEN_TOL``; step ``t -> t+1`` when its bound is not above it. Unmeasured
    samples (inside a certified interval) flag nothing.
    """
    flag_s = fine[:-1] < SCREEN_TOL  # (n, len(need)) samples t0 .. t1-1
    flag_i = (fine[:-1] + fine[1:] - b) / 2 <= SCREEN_TOL
    n = len(fine) - 1
    col = {int(p): c for c, p in enumerate(need.tolist())}
    todo = set(np.flatnonzero(c0 < SCREEN_TOL).tolist())
    todo.update(need[(flag_s | flag_i).any(axis=0)].tolist())
    no_s, no_i = np.zeros(n, bool), np.zeros(n, bool)
    no_s[0] = True  # only the coarse sample t0 is measured for a certified pair
    for p in sorted(todo):
        if kind.done[p]:
            continue
        c = col.get(p)
        if c is None:
            hit = checker.pair(kind.name, p, t0, no_s, no_i, no_i, min_bound)
        else:
            hit = checker.pair(kind.name, p, t0, flag_s[:, c], flag_i[:, c], b[:, c], min_bound)
        _record(hit, kind, p, out)


def _record(hit, kind: _Kind, p: int, out: list) -> None:
    if hit is not None:
        kind.done[p] = True
        out.append((kind, p, hit))


def _collision(model: CollisionModel, kind: _Kind, p: int, hit) -> Collision:
    t, time_, cval = hit
    _, other = kind.kind.other(model, p)
    return Collision(t, kind.name, int(model.arrays.ids[kind.ri[p]]), other, cval, time_)


class _Screen:
    """Numpy/compiled sample clearances of one coarse interval at a time."""

    def __init__(self, model: CollisionModel, traj: np.ndarray, kinds: list[_Kind]):
        self.model, self.traj = model, traj
        self.reach = np.stack([model.reach_alpha, model.reach_beta], axis=1)
        self.online = model.online
        self.parked = model.arrays.parked
        self.rows = [np.arange(len(k.ri)) for k in kinds]
        self.kinds = [k.kind for k in kinds]
        self.empty = np.zeros(0, dtype=np.intp)

    def prepared(self, t0: int, t1: int) -> np.ndarray:
        """Samples ``t0 .. t1`` as float64 with offline robots at their parked angles."""
        return np.where(self.online[None, :, None], self.traj[t0 : t1 + 1], self.parked[None])

    def robot_bounds(self, block: np.ndarray) -> np.ndarray:
        """Motion bound (mm) of every robot over each step of ``block`` (S, N, 2)."""
        return (np.abs(np.diff(block, axis=0)) * self.reach).sum(axis=-1)

    def _eval(self, ang: np.ndarray, rows) -> list[np.ndarray]:
        rows = list(rows) + [self.empty] * (len(PAIR_KINDS) - len(rows))
        c = pair_clearances(self.model, ang, *rows, gradients=False)
        return [k.values(c) for k in self.kinds]

    def sample(self, ang: np.ndarray) -> list[np.ndarray]:
        """Clearances of every pair of every kind at one prepared sample."""
        return self._eval(ang, self.rows)

    def fine(self, block, need, c0, c1) -> list[np.ndarray]:
        """Clearances of the ``need`` pairs at every sample of ``block`` (ends included)."""
        out = [np.empty((len(block), len(nk))) for nk in need]
        for o, a, b, nk in zip(out, c0, c1, need, strict=True):
            o[0], o[-1] = a[nk], b[nk]
        if len(block) > 2 and any(len(nk) for nk in need):
            for s in range(1, len(block) - 1):
                for o, v in zip(out, self._eval(block[s], need), strict=True):
                    o[s] = v
        return out


class _Checker:
    """FCL measurements of single pairs at sampled or interpolated times."""

    def __init__(self, model: CollisionModel, traj: np.ndarray):
        self.model, self.traj = model, traj
        self.n_checks = 0
        self.min_seen = float("inf")
        # latest integer-time measurement per pair: a sample shared by the intervals
        # on both sides of it is measured once
        self.last: dict[tuple[str, int], tuple[int, float]] = {}

    @property
    def fcl(self):
        """The model's FCL backend, built on the first measurement only."""
        from astrobot_mnf.collision.fcl_backend import fcl_backend  # python-fcl: on demand

        return fcl_backend(self.model)

    def _angles(self, time: float, rows: np.ndarray) -> np.ndarray:
        """Angles of robots ``rows`` at fractional step ``time``, offline ones parked."""
        t = min(int(np.floor(time)), len(self.traj) - 1)
        s = time - t
        a = self.traj[t, rows].astype(float)
        if s != 0.0:
            a = a + s * (self.traj[t + 1, rows] - a)
        m = self.model
        return np.where(m.online[rows, None], a, m.arrays.parked[rows])

    def measure(self, kind: str, p: int, time: float) -> float:
        """Clearance of pair ``p`` of ``kind`` at fractional step ``time`` (FCL)."""
        m = self.model
        self.n_checks += 1
        if kind == RR.name:
            ij = m.rr_pairs[p]
            self.fcl.place(ij, self._angles(time, ij))
            c = self.fcl.rr_pair(p)[0]
        elif kind == RF.name:
            i = m.rf_pairs[p, :1]
            self.fcl.place(i, self._angles(time, i))
            c = self.fcl.rf_pair(p)[0]
        else:  # no FCL shape for a disc's complement: analytic, as in the kernel
            idx = np.array([p])
            c = m.boundary_eval(idx, m.geometry(idx, self._angles(time, idx)), False)[0][0]
        c = float(c)
        self.min_seen = min(self.min_seen, c)
        return c

    def pair(self, kind, p, t0, flag_s, flag_i, b, min_bound):
        """First collision ``(step, time, clearance)`` of one pair in steps ``t0 ..``, or None.

        ``flag_s[r]``, ``flag_i[r]`` and ``b[r]`` refer to sample / step ``t0 + r``.
        """

        def at(t):
            hit = self.last.get((kind, p))
            if hit is not None and hit[0] == t:
                return hit[1]
            c = self.measure(kind, p, float(t))
            self.last[(kind, p)] = (t, c)
            return c

        for r in range(len(flag_s)):
            t = t0 + r
            if flag_s[r]:
                c = at(t)
                if c < 0:
                    return t, float(t), c
            if flag_i[r]:
                c0, c1 = at(t), at(t + 1)
                if c0 < 0:
                    return t, float(t), c0
                hit = self._bisect(kind, p, t, 0.0, 1.0, c0, c1, b[r], min_bound)
                if hit is not None:
                    return t, hit[0], hit[1]
        return None

    def _bisect(self, kind, p, t, s0, s1, c0, c1, bnd, min_bound):
        # bnd is the motion bound of the piece [s0, s1]; iterative, earliest piece first
        stack = [(s0, s1, c0, c1, bnd)]
        while stack:
            s0, s1, c0, c1, bnd = stack.pop()
            if c0 + c1 - bnd > 0:
                continue
            if bnd < min_bound:
                return t + s0, min(c0, c1)  # cannot certify: report as contact
            sm = (s0 + s1) / 2
            cm = self.measure(kind, p, t + sm)
            if cm < 0:
                # earlier contact may exist in [s0, sm]: keep refining the left half
                left = self._bisect(kind, p, t, s0, sm, c0, cm, bnd / 2, min_bound)
                return left if left is not None else (t + sm, cm)
            stack.append((sm, s1, cm, c1, bnd / 2))
            stack.append((s0, sm, c0, cm, bnd / 2))
        return None
