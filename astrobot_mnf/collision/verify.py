"""Certify a sampled trajectory collision-free, between samples included.

Motion between samples is linear joint interpolation. For robot ``i`` moving by
``(da, db)`` over an interval, every point of its capsules travels a path no longer
than ``B_i = |da| * R_alpha_i + |db| * R_beta_i``, where ``R_alpha`` is the largest
distance of a capsule surface point from the base and ``R_beta`` from the elbow
(the point's speed is at most ``|alpha'| |p - base| + |beta'| |p - elbow|``).
Clearance is 1-Lipschitz in each body's displacement, so over an interval of
pair bound ``B = B_i + B_j`` (``B_i`` for a fiducial or the boundary) with end
clearances ``c0, c1``::

    min clearance >= (c0 + c1 - B) / 2

An interval with ``c0 + c1 > B`` is therefore certified free. Otherwise it is
bisected: FCL measures the midpoint, each half has half the bound, and the
recursion stops at a collision (clearance < 0), at a certificate, or when the
bound ``B`` of a piece falls below ``min_bound`` mm, in which case the pair is
reported as a contact (conservative: not certified means collision).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np

from astrobot_mnf.collision.model import CollisionModel

#: Numpy clearances within this margin (mm) of a decision are re-measured with FCL.
#: The numpy kernel agrees with FCL to 1e-9 mm (tests), far inside this margin.
SCREEN_TOL = 1e-6


class Collision(NamedTuple):
    """First collision of one pair."""

    step: int  #: sample index at or just before the contact
    kind: str  #: 'robot-robot', 'robot-fiducial' or 'boundary'
    robot: int  #: robot id
    other: int | None  #: other robot id, fiducial id, or None for the boundary
    clearance: float  #: clearance (mm) where the collision was detected (< 0 or contact)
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
    traj = np.asarray(trajectory, dtype=float)
    if traj.ndim != 3 or traj.shape[1:] != (model.n_robots, 2) or len(traj) == 0:
        raise ValueError(
            f"trajectory: expected shape (T, {model.n_robots}, 2) with T >= 1 "
            f"(per-step alpha, beta in rad), got {traj.shape}"
        )
    if not np.isfinite(traj).all():
        raise ValueError("trajectory: contains non-finite angles")
    return np.where(model.online[None, :, None], traj, model.arrays.parked[None])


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
        are taken at their parked angles.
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
    """
    traj = _validate(model, trajectory)
    T = len(traj)
    kinds = [
        ("robot-robot", model.rr_pairs[:, 0], model.rr_pairs[:, 1]),
        ("robot-fiducial", model.rf_pairs[:, 0], None),
    ]
    use_bd = boundary and model.field_radius is not None
    if use_bd:
        kinds.append(("boundary", np.arange(model.n_robots), None))
    step = np.abs(np.diff(traj, axis=0))  # (T-1, N, 2)
    bound = step[..., 0] * model.reach_alpha + step[..., 1] * model.reach_beta
    clear = _screen(model, traj, kinds, bound, stride)
    checker = _Checker(model, traj)
    collisions: list[Collision] = []
    min_c = min(
        (float(v[np.isfinite(v)].min()) for v in clear.values() if np.isfinite(v).any()),
        default=float("inf"),
    )
    for kind, ri, rj in kinds:
        cs = clear[kind]
        b = bound[:, ri] + (bound[:, rj] if rj is not None else 0.0)
        flag_s = cs < SCREEN_TOL
        flag_i = (cs[:-1] + cs[1:] - b) / 2 <= SCREEN_TOL
        for p in np.flatnonzero(flag_s.any(0) | flag_i.any(0)):
            hit = checker.pair(kind, int(p), flag_s[:, p], flag_i[:, p], b[:, p], min_bound)
            if hit is not None:
                t, time_, cval = hit
                ids = model.arrays.ids
                if kind == "robot-robot":
                    other = int(ids[rj[p]])
                elif kind == "robot-fiducial":
                    other = int(model.layout.fiducials[model.rf_pairs[p, 1]].id)
                else:
                    other = None
                collisions.append(Collision(t, kind, int(ids[ri[p]]), other, cval, time_))
    min_c = min(min_c, checker.min_seen)
    collisions.sort(key=lambda c: (c.time, c.kind, c.robot))
    return VerifyReport(
        ok=not collisions,
        n_collisions=len(collisions),
        collisions=collisions,
        min_clearance=min_c,
        n_checks=checker.n_checks,
        n_steps=T,
        n_pairs=sum(len(k[1]) for k in kinds),
    )


def _screen(model: CollisionModel, traj: np.ndarray, kinds, bound: np.ndarray, stride: int) -> dict:
    """Numpy sample clearances ``(T, P)`` per kind; ``inf`` where certified unmeasured."""
    T = len(traj)
    if not (isinstance(stride, int) and stride >= 1):
        raise ValueError(f"stride: must be an integer >= 1, got {stride!r}")
    coarse = np.unique(np.r_[np.arange(0, T, stride), T - 1])
    cum = np.vstack([np.zeros((1, model.n_robots)), np.cumsum(bound, axis=0)])
    sampled = [model.clearances(traj[t], gradients=False) for t in coarse]
    out = {}
    for kind, ri, rj in kinds:
        P = len(ri)
        cs = np.full((T, P), np.inf)
        if kind == "robot-robot":
            cc = np.array([c.rr for c in sampled]).reshape(len(coarse), P)
        elif kind == "robot-fiducial":
            cc = np.array([c.rf for c in sampled]).reshape(len(coarse), P)
        else:
            cc = np.array([c.boundary for c in sampled]).reshape(len(coarse), P)
        cs[coarse] = cc
        if len(coarse) > 1 and P:
            span = cum[coarse[1:]] - cum[coarse[:-1]]  # (I, N) motion bound per interval
            b = span[:, ri] + (span[:, rj] if rj is not None else 0.0)
            need_i, need_p = np.nonzero((cc[:-1] + cc[1:] - b) / 2 <= SCREEN_TOL)
            if need_i.size:
                lo, hi = coarse[need_i] + 1, coarse[need_i + 1]
                count = hi - lo
                t_idx = np.repeat(lo, count) + _ramp(count)
                p_idx = np.repeat(need_p, count)
                cs[t_idx, p_idx] = _pair_values(model, traj, kind, ri, rj, t_idx, p_idx)
        out[kind] = cs
    return out


def _ramp(count: np.ndarray) -> np.ndarray:
    """``0..count[k]-1`` for each k, concatenated."""
    if not count.size:
        return np.zeros(0, dtype=int)
    starts = np.repeat(np.cumsum(count) - count, count)
    return np.arange(int(count.sum())) - starts


def _pair_values(model, traj, kind, ri, rj, t_idx, p_idx) -> np.ndarray:
    """Numpy clearances of pair rows ``p_idx`` of ``kind`` at samples ``t_idx``."""
    i = ri[p_idx]
    gi = model.geometry(i, traj[t_idx, i])
    if kind == "robot-robot":
        j = rj[p_idx]
        return model.rr_eval(p_idx, gi, model.geometry(j, traj[t_idx, j]), False)[0]
    if kind == "robot-fiducial":
        return model.rf_eval(p_idx, gi, False)[0]
    return model.boundary_eval(i, gi, False)[0]


class _Checker:
    """FCL measurements of single pairs at sampled or interpolated times."""

    def __init__(self, model: CollisionModel, traj: np.ndarray):
        self.model, self.traj = model, traj
        self.fcl = model.fcl if (len(model.rr_pairs) or len(model.rf_pairs)) else None
        self.n_checks = 0
        self.min_seen = float("inf")

    def _angles(self, time: float) -> np.ndarray:
        t = min(int(np.floor(time)), len(self.traj) - 1)
        s = time - t
        if s == 0.0:
            return self.traj[t]
        return self.traj[t] + s * (self.traj[t + 1] - self.traj[t])

    def measure(self, kind: str, p: int, time: float) -> float:
        """Clearance of pair ``p`` of ``kind`` at fractional step ``time`` (FCL)."""
        m, ang = self.model, self._angles(time)
        self.n_checks += 1
        if kind == "robot-robot":
            ij = m.rr_pairs[p]
            self.fcl.place(ij, ang[ij])
            c = self.fcl.rr_pair(p)[0]
        elif kind == "robot-fiducial":
            i = m.rf_pairs[p, :1]
            self.fcl.place(i, ang[i])
            c = self.fcl.rf_pair(p)[0]
        else:  # no FCL shape for a disc's complement: analytic, as in the kernel
            idx = np.array([p])
            c = m.boundary_eval(idx, m.geometry(idx, ang[idx]), False)[0][0]
        c = float(c)
        self.min_seen = min(self.min_seen, c)
        return c

    def pair(self, kind, p, flag_s, flag_i, b, min_bound):
        """First collision ``(step, time, clearance)`` of one pair, or None."""
        T = len(flag_s)
        cache: dict[int, float] = {}

        def at(t):
            if t not in cache:
                cache[t] = self.measure(kind, p, float(t))
            return cache[t]

        for t in range(T):
            if flag_s[t] and at(t) < 0:
                return t, float(t), cache[t]
            if t < T - 1 and flag_i[t]:
                c0, c1 = at(t), at(t + 1)
                if c0 < 0:
                    return t, float(t), c0
                hit = self._bisect(kind, p, t, 0.0, 1.0, c0, c1, b[t], min_bound)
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
