"""Streaming verify gives the verdicts, collisions and minimum clearance of the old one.

``reference_verify`` below is the implementation before streaming (commit 3b625ed):
it builds full ``(T, pairs)`` screening arrays with the numpy kernel. The streaming
``verify`` must agree with it on every field of the report.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from astrobot_mnf.collision import CollisionModel, verify
from astrobot_mnf.collision.fcl_backend import fcl_backend
from astrobot_mnf.collision.verify import SCREEN_TOL, Collision, VerifyReport
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout import preset_layout
from astrobot_mnf.layout.hexgrid import GEOMETRIES, HexSpec, generate_hex


def _alpha_layout():
    """Alpha capsules, fiducials, a field boundary and one offline robot."""
    geo = dataclasses.replace(GEOMETRIES["sdss-v"], alpha_collision=(0.0, 7.4, 1.5))
    spec = HexSpec(geometry=geo, pitch=22.4, rings=3, fiducial_every=2, clip_radius=60.0)
    lay = generate_hex(spec, name="alpha-verify")
    robots = list(lay.robots)
    robots[2] = dataclasses.replace(robots[2], offline=True, offline_angles=(1.0, 0.5))
    return dataclasses.replace(lay, robots=tuple(robots))


@pytest.fixture(scope="module")
def models():
    return {
        "demo-19": CollisionModel(preset_layout("demo-19")),
        "sdss-v-like": CollisionModel(preset_layout("sdss-v-like")),
        "alpha": CollisionModel(_alpha_layout()),
    }


def _linear(m, seed, amplitude, steps):
    """Fold to a random nearby configuration, joint-linear, ``steps + 1`` samples."""
    rng = np.random.default_rng(seed)
    a = m.arrays.fold
    lo = np.stack([m.arrays.alpha_limits[:, 0], m.arrays.beta_limits[:, 0]], axis=1)
    hi = np.stack([m.arrays.alpha_limits[:, 1], m.arrays.beta_limits[:, 1]], axis=1)
    b = np.clip(a + amplitude * rng.uniform(-1.0, 0.0, a.shape) * [1.0, 0.8], lo, hi)
    s = np.linspace(0.0, 1.0, steps + 1)[:, None, None]
    return a[None] + s * (b - a)[None]


def _wiggle(m, seed, steps):
    """A non-linear path: each robot's joints oscillate around the fold."""
    rng = np.random.default_rng(seed)
    amp = rng.uniform(0.0, 0.6, (1, m.n_robots, 2))
    ph = rng.uniform(0, 2 * np.pi, (1, m.n_robots, 2))
    t = np.linspace(0.0, 3.0, steps + 1)[:, None, None]
    q = m.arrays.fold[None] - amp * (1 - np.cos(t + ph)) / 2
    lo = np.stack([m.arrays.alpha_limits[:, 0], m.arrays.beta_limits[:, 0]], axis=1)
    return np.maximum(q, lo[None])


def _extend(m, seed, steps):
    """Arms unfold to random alpha and a nearly straight beta: fiducials and boundary hit."""
    rng = np.random.default_rng(seed)
    b = np.stack([rng.uniform(0.0, 2 * np.pi, m.n_robots), np.full(m.n_robots, 0.2)], axis=1)
    a = m.arrays.fold
    s = np.linspace(0.0, 1.0, steps + 1)[:, None, None]
    return a[None] + s * (b - a)[None]


def _traj(m, shape, seed, amp, steps):
    if shape == "linear":
        return _linear(m, seed, amp, steps)
    return _wiggle(m, seed, steps) if shape == "wiggle" else _extend(m, seed, steps)


def _same(new: VerifyReport, old: VerifyReport):
    assert new.ok == old.ok
    assert new.n_collisions == old.n_collisions
    assert (new.n_steps, new.n_pairs, new.n_checks) == (old.n_steps, old.n_pairs, old.n_checks)
    assert new.min_clearance == pytest.approx(old.min_clearance, abs=1e-9)
    assert len(new.collisions) == len(old.collisions)
    for a, b in zip(new.collisions, old.collisions, strict=True):
        assert (a.step, a.kind, a.robot, a.other) == (b.step, b.kind, b.robot, b.other)
        assert a.time == pytest.approx(b.time, abs=1e-12)
        assert a.clearance == pytest.approx(b.clearance, abs=1e-9)


CASES = [
    ("demo-19", "linear", 0, 3.0, 60),
    ("demo-19", "linear", 1, 3.0, 60),
    ("demo-19", "linear", 2, 3.0, 17),
    ("demo-19", "wiggle", 3, None, 45),
    ("sdss-v-like", "linear", 0, 0.6, 40),
    ("sdss-v-like", "wiggle", 1, None, 33),
    ("alpha", "linear", 0, 2.5, 40),
    ("alpha", "wiggle", 1, None, 50),
    ("alpha", "wiggle", 2, None, 1),
    ("alpha", "extend", 0, None, 30),
]


@pytest.mark.parametrize("name,shape,seed,amp,steps", CASES)
@pytest.mark.parametrize("stride", [1, 3, 8])
def test_streaming_matches_reference(models, name, shape, seed, amp, steps, stride):
    m = models[name]
    traj = _traj(m, shape, seed, amp, steps)
    _same(verify(m, traj, stride=stride), reference_verify(m, traj, stride=stride))


@pytest.mark.parametrize("case", [CASES[0], CASES[6]])
def test_numpy_kernel_gives_the_same_report(models, case, monkeypatch):
    name, shape, seed, amp, steps = case
    m = models[name]
    traj = _traj(m, shape, seed, amp, steps)
    compiled = verify(m, traj)
    monkeypatch.setenv("ASTROBOT_MNF_KERNEL", "numpy")
    _same(verify(m, traj), compiled)


def test_cases_cover_collisions_and_clean_paths(models):
    verdicts = set()
    kinds = set()
    for name, shape, seed, amp, steps in CASES:
        m = models[name]
        traj = _traj(m, shape, seed, amp, steps)
        rep = verify(m, traj)
        verdicts.add(rep.ok)
        kinds.update(c.kind for c in rep.collisions)
    assert verdicts == {True, False}
    assert kinds == {"robot-robot", "robot-obstacle", "boundary"}


def test_single_sample_and_boundary_off(models):
    m = models["alpha"]
    traj = _wiggle(m, 4, 20)
    for t in (traj[:1], traj[5:6], traj[:2]):
        _same(verify(m, t), reference_verify(m, t))
    _same(verify(m, traj, boundary=False), reference_verify(m, traj, boundary=False))


def test_float32_path_is_read_as_is(models):
    m = models["demo-19"]
    traj = _linear(m, 0, 3.0, 60).astype(np.float32)
    _same(verify(m, traj), reference_verify(m, traj.astype(float)))


def test_bad_trajectories_raise(models):
    m = models["demo-19"]
    with pytest.raises(InputError, match="shape"):
        verify(m, np.zeros((3, m.n_robots, 3)))
    bad = _linear(m, 0, 1.0, 10)
    bad[7, 4, 1] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        verify(m, bad)
    with pytest.raises(InputError, match="stride"):
        verify(m, bad[:3], stride=2.0)


# -- the pre-streaming implementation, kept as the reference -------------------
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


def reference_verify(
    model: CollisionModel,
    trajectory,
    *,
    min_bound: float = 1e-7,
    boundary: bool = True,
    stride: int = 8,
) -> VerifyReport:
    """The verify of commit 3b625ed (full (T, pairs) screening arrays)."""
    traj = _validate(model, trajectory)
    T = len(traj)
    kinds = [
        ("robot-robot", model.rr_pairs[:, 0], model.rr_pairs[:, 1]),
        ("robot-obstacle", model.rf_pairs[:, 0], None),
    ]
    use_bd = boundary and model.field_radius is not None
    if use_bd:
        kinds.append(("boundary", np.arange(model.n_robots), None))
    step = np.abs(np.diff(traj, axis=0))  # (T-1, N, 2)
    bound = step[..., 0] * model.reach_alpha + step[..., 1] * model.reach_beta
    clear = _screen(model, traj, kinds, bound, stride)
    checker = _RefChecker(model, traj)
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
                elif kind == "robot-obstacle":
                    other = int(model.obstacle_of(model.rf_pairs[p, 1]).id)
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
        elif kind == "robot-obstacle":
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
    if kind == "robot-obstacle":
        return model.rf_eval(p_idx, gi, False)[0]
    return model.boundary_eval(i, gi, False)[0]


class _RefChecker:
    """FCL measurements of single pairs at sampled or interpolated times."""

    def __init__(self, model: CollisionModel, traj: np.ndarray):
        self.model, self.traj = model, traj
        self.fcl = fcl_backend(model) if (len(model.rr_pairs) or len(model.rf_pairs)) else None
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
        elif kind == "robot-obstacle":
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
