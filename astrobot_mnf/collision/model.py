"""The collision model of a layout: capsules, neighbour pairs, numpy clearances.

Shapes (all in the focal plane, mm):

- each robot's beta arm is a capsule: a segment along the beta axis from
  ``beta_capsule[0]`` to ``beta_capsule[1]`` mm past the elbow, radius
  ``beta_capsule[2] + buffer``; where the layout defines one, the alpha arm is a
  capsule along the alpha axis measured from the base;
- every static obstacle (fiducial, GFA, ...) is a set of capsules (a disc is a
  capsule of zero length; :mod:`astrobot_mnf.layout.obstacles`), radii as given;
- the optional field boundary is the circle of radius ``field_radius``: the one
  shape robots must stay *inside*, so it is its own pair kind.

Pairs come in three kinds: robot-robot (``rr``), robot-obstacle capsule (``rf``,
f for fixed) and robot-boundary (``bd``).

Offline robots are fixed obstacles: whatever the ``angles`` array holds for
them, they are placed at their ``parked`` angles, and their gradients are zero.
"""

from __future__ import annotations

import math
from itertools import product
from typing import NamedTuple

import numpy as np

from astrobot_mnf import kinematics as kin
from astrobot_mnf import numerics as nm
from astrobot_mnf.collision.clearance import Clearances
from astrobot_mnf.errors import InputError
from astrobot_mnf.layout.model import Layout
from astrobot_mnf.segments import point_segment, segment_segment
from astrobot_mnf.spatial import close_pairs

ALPHA_SLOT, BETA_SLOT = 0, 1
#: Axis distances below this (mm) have no defined normal: gradients there are 0.
NORMAL_EPS = 1e-12


class CollisionMasks(NamedTuple):
    """Boolean masks of ``clearance < 0`` for one configuration."""

    rr: np.ndarray  #: (P,) robot-robot pairs in collision
    rf: np.ndarray  #: (F,) robot-obstacle pairs in collision
    boundary: np.ndarray  #: (N,) robots crossing the field boundary (all False if none)


class Geometry(NamedTuple):
    """Capsule axes of a set of robots at given angles."""

    seg: np.ndarray  # (M, 2 slots, 2 ends, 2): alpha slot is nan where absent
    base: np.ndarray  # (M, 2)
    elbow: np.ndarray  # (M, 2)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


class CollisionModel:
    """Collision shapes and neighbour pairs of a layout, built once.

    Parameters
    ----------
    layout : Layout
        The focal plane.
    buffer : float
        Extra clearance (mm, >= 0) added to every robot capsule radius (the layout's
        radii already include the instrument's own buffer). Obstacle radii are
        taken as they are.

    Attributes
    ----------
    rr_pairs : ndarray of int, shape (P, 2)
        Robot index pairs ``i < j`` whose capsules can touch for some angles.
    rf_pairs : ndarray of int, shape (F, 2)
        ``(robot index, obstacle capsule row)`` pairs that can touch; rows index
        ``obstacle_seg`` (``Layout.obstacle_capsules``).
    obstacle_seg : ndarray, shape (K, 2, 2)
        Obstacle capsule axes ``[row, end, xy]`` (both ends equal for a disc).
    obstacle_radius : ndarray, shape (K,)
        Obstacle capsule radii (mm).
    radius : ndarray, shape (N, 2)
        Capsule radii (buffer included), columns alpha (nan if absent), beta.
    reach_alpha : ndarray, shape (N,)
        Largest distance of any capsule surface point from the base (mm): the
        lever arm of the alpha joint.
    reach_beta : ndarray, shape (N,)
        Largest distance of any beta-capsule surface point from the elbow (mm).
    slots : list of int
        Capsule slots some robot has (``BETA_SLOT``, plus ``ALPHA_SLOT`` when any
        robot has an alpha capsule).
    combos : ndarray of int, shape (K, 2)
        Every (slot of i, slot of j) combination a robot-robot pair is measured over.
    """

    def __init__(self, layout: Layout, buffer: float = 0.0):
        if not isinstance(layout, Layout):
            raise InputError(f"layout: expected a Layout, got {type(layout).__name__}")
        buffer = float(buffer)
        if not math.isfinite(buffer) or buffer < 0:
            raise InputError(f"buffer: must be a finite number >= 0 mm, got {buffer!r}")
        self.layout = layout
        self.buffer = buffer
        arr = self.arrays = layout.arrays
        self.n_robots = len(arr.ids)
        self.has_alpha = arr.has_alpha_capsule.copy()
        self.cap_span = np.stack([arr.alpha_capsule[:, :2], arr.beta_capsule[:, :2]], axis=1)
        self.radius = np.stack([arr.alpha_capsule[:, 2], arr.beta_capsule[:, 2]], axis=1) + buffer
        self.online = ~arr.offline
        self._all_online = bool(self.online.all())
        caps = layout.obstacle_capsules
        self.obstacle_seg, self.obstacle_radius = caps.seg, caps.radius
        self.obstacle_owner = caps.owner
        # rows with a real segment; discs keep the point-to-segment kernel
        self.obstacle_long = np.any(caps.seg[:, 0] != caps.seg[:, 1], axis=1)
        self.field_radius = layout.field_radius
        bs = np.abs(arr.beta_capsule[:, :2]).max(1)
        self.reach_beta = bs + self.radius[:, BETA_SLOT]
        reach = arr.alpha_len + self.reach_beta
        alpha_reach = np.abs(arr.alpha_capsule[:, :2]).max(1) + self.radius[:, ALPHA_SLOT]
        self.reach_alpha = np.where(self.has_alpha, np.fmax(reach, alpha_reach), reach)
        # only slots some robot has take part, so alpha-less layouts pay for one combo
        self.slots = [ALPHA_SLOT, BETA_SLOT] if self.has_alpha.any() else [BETA_SLOT]
        self.combos = np.array(list(product(self.slots, self.slots)), dtype=int)
        self.rr_pairs, self.rf_pairs = self._neighbours()

    # -- construction --------------------------------------------------------
    def _neighbours(self) -> tuple[np.ndarray, np.ndarray]:
        base, reach = self.arrays.base, self.reach_alpha
        rmax = float(reach.max())
        if self.n_robots > 1:
            cand = close_pairs(base, 2 * rmax)
            d = np.linalg.norm(base[cand[:, 0]] - base[cand[:, 1]], axis=1)
            rr = cand[d < reach[cand[:, 0]] + reach[cand[:, 1]]]
            rr = rr[np.lexsort((rr[:, 1], rr[:, 0]))]
        else:
            rr = np.zeros((0, 2), dtype=int)
        rf, _ = self.layout.obstacle_capsules.near(base, reach)
        rf = rf[np.lexsort((rf[:, 1], rf[:, 0]))]
        return rr.astype(np.intp), rf.astype(np.intp)

    def obstacle_of(self, row: int):
        """The layout :class:`~astrobot_mnf.layout.obstacles.Obstacle` that owns
        obstacle capsule ``row`` (the second column of ``rf_pairs``)."""
        return self.layout.obstacles[int(self.obstacle_owner[row])]

    # -- input ---------------------------------------------------------------
    def prepare(self, angles) -> np.ndarray:
        """Validate ``angles`` (N, 2) and put offline robots at their parked angles.

        Raises
        ------
        ValueError
            If the shape is not ``(n_robots, 2)`` or a value is not finite.
        """
        ang = np.asarray(angles, dtype=float)
        if ang.shape != (self.n_robots, 2):
            raise InputError(
                f"angles: expected shape ({self.n_robots}, 2) (alpha, beta in rad "
                f"per robot), got {ang.shape}"
            )
        if not np.isfinite(ang).all():
            bad = int(np.argwhere(~np.isfinite(ang))[0, 0])
            raise InputError(f"angles: non-finite value for robot index {bad}")
        if self._all_online:  # nothing to park (the common case): no copy
            return ang
        return np.where(self.online[:, None], ang, self.arrays.parked)

    # -- geometry ------------------------------------------------------------
    def geometry(self, idx: np.ndarray, ang: np.ndarray) -> Geometry:
        """Capsule axes of robots ``idx`` (M,) at angle rows ``ang`` (M, 2)."""
        arr = self.arrays
        base = arr.base[idx]
        ua, ub, elbow = kin.arm_frame(arr.orientation[idx], base, arr.alpha_len[idx], ang)
        span = self.cap_span[idx]  # (M, 2, 2)
        seg = np.empty((len(idx), 2, 2, 2))
        seg[:, ALPHA_SLOT] = base[:, None] + span[:, ALPHA_SLOT, :, None] * ua[:, None]
        seg[:, BETA_SLOT] = elbow[:, None] + span[:, BETA_SLOT, :, None] * ub[:, None]
        return Geometry(seg, base, elbow)

    @staticmethod
    def _grad(n: np.ndarray, w: np.ndarray, g: Geometry, slot: np.ndarray) -> np.ndarray:
        # d|w - x|/dq along unit n for a point w rigidly fixed to the arm: the
        # alpha joint rotates w about the base, beta about the elbow (beta-arm only)
        ga = _cross(w - g.base, n)
        gb = np.where(slot == BETA_SLOT, _cross(w - g.elbow, n), 0.0)
        return np.stack([ga, gb], axis=-1)

    def rr_eval(self, pairs: np.ndarray, gi: Geometry, gj: Geometry, gradients: bool = True):
        """Robot-robot clearance of pair rows ``pairs`` (M,) with geometries of i and j.

        Returns ``(clearance, w_i, w_j, grad_i, grad_j)``; gradients are ``None``
        when ``gradients`` is False. Offline robots are not zeroed here.
        """
        i, j = self.rr_pairs[pairs, 0], self.rr_pairs[pairs, 1]
        si, sj = self.combos[:, 0], self.combos[:, 1]
        d, wi, wj = segment_segment(
            gi.seg[:, si, 0], gi.seg[:, si, 1], gj.seg[:, sj, 0], gj.seg[:, sj, 1]
        )  # (M, K)
        c = d - self.radius[i][:, si] - self.radius[j][:, sj]
        if len(self.combos) > 1:
            c = np.where(np.isnan(c), np.inf, c)  # absent alpha capsules
            k = np.argmin(c, axis=1)
        else:
            k = np.zeros(len(pairs), dtype=int)
        row = np.arange(len(pairs))
        c, d, wi, wj = c[row, k], d[row, k], wi[row, k], wj[row, k]
        if not gradients:
            return c, wi, wj, None, None
        n = (wj - wi) / np.where(d > NORMAL_EPS, d, np.inf)[:, None]
        return c, wi, wj, -self._grad(n, wi, gi, si[k]), self._grad(n, wj, gj, sj[k])

    def rf_eval(self, pairs: np.ndarray, gi: Geometry, gradients: bool = True):
        """Robot-obstacle clearance of rows ``pairs`` (M,): ``(clearance, witness, grad)``.

        The witness is the nearest point on the robot's capsule axis.
        """
        i, f = self.rf_pairs[pairs, 0], self.rf_pairs[pairs, 1]
        slots = np.array(self.slots)
        a0, a1 = gi.seg[:, slots, 0], gi.seg[:, slots, 1]
        o0 = self.obstacle_seg[f, 0][:, None]
        d, _, w = point_segment(o0, a0, a1)
        v = np.broadcast_to(o0, w.shape)
        long = self.obstacle_long[f]
        if long.any():  # segment obstacles: the exact segment-segment distance
            o1 = self.obstacle_seg[f, 1][:, None]
            ds, ws, vs = segment_segment(a0[long], a1[long], o0[long], o1[long])
            d, w, v = d.copy(), w.copy(), v.copy()
            d[long], w[long], v[long] = ds, ws, vs
        c = d - self.radius[i][:, slots] - self.obstacle_radius[f][:, None]
        c = np.where(np.isnan(c), np.inf, c)
        k = np.argmin(c, axis=1)
        row = np.arange(len(pairs))
        c, d, w, v = c[row, k], d[row, k], w[row, k], v[row, k]
        if not gradients:
            return c, w, None
        n = (v - w) / np.where(d > NORMAL_EPS, d, np.inf)[:, None]
        return c, w, -self._grad(n, w, gi, slots[k])

    def boundary_eval(self, idx: np.ndarray, g: Geometry, gradients: bool = True):
        """Field-boundary clearance of robots ``idx``: ``(clearance, grad)`` or Nones."""
        if self.field_radius is None:
            return None, None
        # |p| is convex, so the farthest point of a segment is one of its ends
        ends = g.seg.reshape(len(idx), 4, 2)
        slot = np.repeat(np.array([ALPHA_SLOT, BETA_SLOT]), 2)
        rad = np.repeat(self.radius[idx], 2, axis=1)
        norm = nm.hypot(ends[..., 0], ends[..., 1])
        ext = np.where(np.isnan(norm), -np.inf, norm + rad)
        k = np.argmax(ext, axis=1)
        row = np.arange(len(idx))
        c = self.field_radius - ext[row, k]
        if not gradients:
            return c, None
        e, nrm = ends[row, k], norm[row, k]
        u = e / np.where(nrm > NORMAL_EPS, nrm, np.inf)[:, None]
        return c, -self._grad(u, e, g, slot[k])

    # -- public queries ------------------------------------------------------
    def clearances(self, angles, gradients: bool = True) -> Clearances:
        """Clearances of all neighbour pairs (numpy kernel), with gradients.

        Parameters
        ----------
        angles : array_like, shape (N, 2)
            ``(alpha, beta)`` per robot (rad). Offline rows are replaced by the
            robots' parked angles.
        gradients : bool
            Compute the gradients (else the gradient fields are zero arrays).

        Returns
        -------
        Clearances
        """
        ang = self.prepare(angles)
        allr = np.arange(self.n_robots)
        g = self.geometry(allr, ang)
        P, F = len(self.rr_pairs), len(self.rf_pairs)
        i, j = self.rr_pairs[:, 0], self.rr_pairs[:, 1]
        gi = Geometry(g.seg[i], g.base[i], g.elbow[i])
        gj = Geometry(g.seg[j], g.base[j], g.elbow[j])
        rr, wi, wj, gri, grj = self.rr_eval(np.arange(P), gi, gj, gradients)
        fi = self.rf_pairs[:, 0]
        gf = Geometry(g.seg[fi], g.base[fi], g.elbow[fi])
        rf, wf, grf = self.rf_eval(np.arange(F), gf, gradients)
        bd, gbd = self.boundary_eval(allr, g, gradients)
        on = self.online
        if gradients:
            gri, grj, grf = gri * on[i, None], grj * on[j, None], grf * on[fi, None]
            gbd = gbd * on[:, None] if gbd is not None else None
        else:
            gri, grj, grf = np.zeros((P, 2)), np.zeros((P, 2)), np.zeros((F, 2))
            gbd = np.zeros((self.n_robots, 2)) if bd is not None else None
        return Clearances(rr, gri, grj, rf, grf, bd, gbd, wi, wj, wf)
