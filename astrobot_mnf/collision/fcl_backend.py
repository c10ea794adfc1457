"""python-fcl objects for a :class:`CollisionModel` and FCL clearance queries.

FCL is the checker of record. Capsules live in 3-D along their local z axis,
centred at the origin; each one is placed in the ``z = 0`` plane with a rotation
taking z to the segment direction. Obstacle capsules of positive length are
placed the same way; disc obstacles (zero length) are placed as ``fcl.Sphere`` by
default: in the ``z = 0`` plane its cross-section is exactly the disc, and FCL's
sphere-capsule distance is analytic, while ``fcl.Cylinder`` (also available,
``fiducial_shape="cylinder"``) goes through GJK and is only good to about 1e-6 mm.

What FCL returns (python-fcl 0.7, checked in the tests): nearest points are in the
world frame, on the shapes' surfaces. Capsule-capsule distance is signed (axis
distance minus radii) even when penetrating; sphere-capsule returns ``-1`` with
zero nearest points when the shapes overlap. For any negative result we re-query
the axes themselves (shapes of radius :data:`CORE_RADIUS`) and subtract the true
radii, so FCL clearances follow the numpy definition (axis distance minus radii).
"""

from __future__ import annotations

import weakref

import fcl
import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.collision.clearance import Clearances
from astrobot_mnf.collision.model import ALPHA_SLOT, BETA_SLOT, NORMAL_EPS, CollisionModel
from astrobot_mnf.errors import InputError
from astrobot_mnf.segments import point_segment

#: Radius (mm) of the thin "axis" shapes used to resolve penetrating pairs.
CORE_RADIUS = 1e-12


def _rotation(u: np.ndarray) -> np.ndarray:
    # columns: x' = in-plane normal, y' = world z, z' = segment direction (right-handed)
    c, s = u
    return np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])


class FCLBackend:
    """FCL collision objects of a model and clearance queries through them.

    Parameters
    ----------
    model : CollisionModel
        The model whose capsules, obstacles and pairs to mirror.
    fiducial_shape : {"sphere", "cylinder"}
        FCL shape standing for a disc obstacle.
    """

    def __init__(self, model: CollisionModel, fiducial_shape: str = "sphere"):
        if fiducial_shape not in ("sphere", "cylinder"):
            raise InputError(
                f"fiducial_shape: expected 'sphere' or 'cylinder', got {fiducial_shape!r}"
            )
        self.model = model
        self._request = fcl.DistanceRequest(enable_nearest_points=True)
        self._caps: dict[tuple[int, int], tuple[fcl.CollisionObject, fcl.CollisionObject]] = {}
        for r in range(model.n_robots):
            for slot in (ALPHA_SLOT, BETA_SLOT):
                if slot == ALPHA_SLOT and not model.has_alpha[r]:
                    continue
                length = float(np.diff(model.cap_span[r, slot])[0])
                rad = float(model.radius[r, slot])
                self._caps[r, slot] = (
                    fcl.CollisionObject(fcl.Capsule(rad, length)),
                    fcl.CollisionObject(fcl.Capsule(CORE_RADIUS, length)),
                )
        self._fids = []
        for (p0, p1), rad in zip(model.obstacle_seg, model.obstacle_radius, strict=True):
            rad, length = float(rad), float(nm.hypot(*(p1 - p0)))
            centre = np.array([(p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2, 0.0])
            if length > 0:
                tf = fcl.Transform(_rotation((p1 - p0) / length), centre)
                shape, core = fcl.Capsule(rad, length), fcl.Capsule(CORE_RADIUS, length)
            else:
                tf = fcl.Transform(centre)
                core = fcl.Sphere(CORE_RADIUS)
                shape = (
                    fcl.Sphere(rad) if fiducial_shape == "sphere" else fcl.Cylinder(rad, 10 * rad)
                )
            self._fids.append((fcl.CollisionObject(shape, tf), fcl.CollisionObject(core, tf)))
        self.n_queries = 0

    def place(self, robots, ang: np.ndarray) -> None:
        """Move the capsules of robot indices ``robots`` to angle rows ``ang``."""
        robots = np.asarray(robots, dtype=np.intp)
        g = self.model.geometry(robots, ang)
        for k, r in enumerate(robots.tolist()):
            for slot in (ALPHA_SLOT, BETA_SLOT):
                objs = self._caps.get((r, slot))
                if objs is None:
                    continue
                p0, p1 = g.seg[k, slot]
                d = p1 - p0
                tf = fcl.Transform(
                    _rotation(d / nm.hypot(*d)),
                    np.array([(p0[0] + p1[0]) / 2, (p0[1] + p1[1]) / 2, 0.0]),
                )
                objs[0].setTransform(tf)
                objs[1].setTransform(tf)

    def _distance(self, a, b, ra: float, rb: float):
        """Clearance and axis witness points of two placed objects (full, core)."""
        res = fcl.DistanceResult()
        d = fcl.distance(a[0], b[0], self._request, res)
        self.n_queries += 1
        if d > 0:
            pa, pb = (np.asarray(p[:2]) for p in res.nearest_points)
            n = (pb - pa) / d
            return d, pa - ra * n, pb + rb * n
        # penetration: measure the axes with the thin core shapes
        res = fcl.DistanceResult()
        dc = fcl.distance(a[1], b[1], self._request, res)
        self.n_queries += 1
        pa, pb = (np.asarray(p[:2]) for p in res.nearest_points)
        if dc > 0:
            axis = dc + 2 * CORE_RADIUS
            n = (pb - pa) / dc
            return axis - ra - rb, pa - CORE_RADIUS * n, pb + CORE_RADIUS * n
        mid = (pa + pb) / 2  # axes cross: the witness is the crossing point
        return -ra - rb, mid, mid

    def rr_pair(self, p: int) -> tuple[float, np.ndarray, np.ndarray, int, int]:
        """Clearance of placed pair row ``p``: ``(c, w_i, w_j, slot_i, slot_j)``."""
        m = self.model
        i, j = m.rr_pairs[p]
        best = None
        for si, sj in m.combos.tolist():
            a, b = self._caps.get((i, si)), self._caps.get((j, sj))
            if a is None or b is None:
                continue
            c, wi, wj = self._distance(a, b, m.radius[i, si], m.radius[j, sj])
            if best is None or c < best[0]:
                best = (c, wi, wj, si, sj)
        return best

    def rf_pair(self, p: int) -> tuple[float, np.ndarray, int]:
        """Clearance of placed robot-obstacle row ``p``: ``(c, w, slot)``."""
        m = self.model
        i, f = m.rf_pairs[p]
        best = None
        for s in m.slots:
            a = self._caps.get((i, s))
            if a is None:
                continue
            c, w, _ = self._distance(a, self._fids[f], m.radius[i, s], m.obstacle_radius[f])
            if best is None or c < best[0]:
                best = (c, w, s)
        return best

    def clearances(self, ang: np.ndarray) -> Clearances:
        """FCL clearances of all pairs at prepared angles ``ang`` (N, 2).

        The field boundary has no FCL shape (a disc's complement is not convex);
        its clearance is computed analytically as in the numpy kernel.
        """
        m = self.model
        allr = np.arange(m.n_robots)
        self.place(allr, ang)
        g = m.geometry(allr, ang)
        P, F = len(m.rr_pairs), len(m.rf_pairs)
        rr, wi, wj = np.empty(P), np.empty((P, 2)), np.empty((P, 2))
        si, sj = np.empty(P, int), np.empty(P, int)
        for p in range(P):
            rr[p], wi[p], wj[p], si[p], sj[p] = self.rr_pair(p)
        rf, wf, sf = np.empty(F), np.empty((F, 2)), np.empty(F, int)
        for p in range(F):
            rf[p], wf[p], sf[p] = self.rf_pair(p)
        i, j, fi = m.rr_pairs[:, 0], m.rr_pairs[:, 1], m.rf_pairs[:, 0]

        def sub(idx):
            return type(g)(g.seg[idx], g.base[idx], g.elbow[idx])

        d = np.linalg.norm(wj - wi, axis=1)
        n = (wj - wi) / np.where(d > NORMAL_EPS, d, np.inf)[:, None]
        on = m.online
        gri = -m._grad(n, wi, sub(i), si) * on[i, None]
        grj = m._grad(n, wj, sub(j), sj) * on[j, None]
        # the obstacle's axis point nearest the robot's witness (its centre for a disc)
        o = m.obstacle_seg[m.rf_pairs[:, 1]]
        fxy = point_segment(wf, o[:, 0], o[:, 1])[2]
        df = np.linalg.norm(fxy - wf, axis=1)
        nf = (fxy - wf) / np.where(df > NORMAL_EPS, df, np.inf)[:, None]
        grf = -m._grad(nf, wf, sub(fi), sf) * on[fi, None]
        bd, gbd = m.boundary_eval(allr, g, True)
        if gbd is not None:
            gbd = gbd * on[:, None]
        return Clearances(rr, gri, grj, rf, grf, bd, gbd, wi, wj, wf)


_BACKENDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def fcl_backend(model: CollisionModel) -> FCLBackend:
    """The model's :class:`FCLBackend` (sphere discs), built on first use and kept
    while the model lives (building one places an FCL object per capsule)."""
    backend = _BACKENDS.get(model)
    if backend is None:
        backend = _BACKENDS[model] = FCLBackend(model)
    return backend


def fcl_clearances(model: CollisionModel, angles: np.ndarray) -> Clearances:
    """``model.clearances(angles)`` computed with python-fcl (the checker of record)."""
    return fcl_backend(model).clearances(model.prepare(angles))
