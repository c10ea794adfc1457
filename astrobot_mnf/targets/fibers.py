"""Targets that name a fiber: x, y for an offset fiber (SDSS-V metrology/apogee/boss).

A target row may name one of the fibers its robot carries (``Robot.fibers``); its
``x, y`` is then where *that* fiber must go, and the joint angles come from
:func:`astrobot_mnf.kinematics.inverse_fiber` with the fiber's beta-arm-frame
offset. Rows without a fiber keep the default fiber (``beta_len`` on the beta axis).
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf import kinematics as kin
from astrobot_mnf import numerics as nm


def apply_fibers(layout, arr, targets, rows, slots, xy, ik, ok, geometric, rmin, rmax) -> set:
    """Re-solve the x, y targets that name a fiber, in place.

    Parameters
    ----------
    layout : Layout
    arr : RobotArrays
        ``layout.arrays``.
    targets : Targets
        The targets; ``targets.fibers`` names a fiber per row ("" for none).
    rows, slots : ndarray of int
        Target rows in play and the robot index of each.
    xy : ndarray, shape (N, 2)
        Per-robot fiber target (the base for robots without an x, y target).
    ik, ok, geometric, rmin, rmax : ndarray
        Per-robot inverse kinematics, its success, the patrol-annulus test and the
        annulus radii of the default fiber; the rows of robots whose target names
        a fiber are overwritten with that fiber's.

    Returns
    -------
    set of int
        Robot indices whose target names a fiber the robot does not carry.
    """
    names = getattr(targets, "fibers", ())
    if not len(names) or not len(rows):
        return set()
    missing: set[int] = set()
    given = np.asarray([names[k] for k in rows.tolist()], dtype=object)
    use = (given != "") & ~targets.given_as_angles[rows]
    for name in sorted(set(given[use].tolist())):
        sel = slots[use & (given == name)]
        off = layout.fiber_offsets(name)
        lacks = sel[np.isnan(off[sel, 0])]
        missing.update(lacks.tolist())
        sel = sel[~np.isnan(off[sel, 0])]
        if not sel.size:
            continue
        full = np.column_stack([arr.beta_len, np.zeros_like(arr.beta_len)])
        full[sel] = off[sel]
        ang, good = kin.inverse_fiber(arr, xy, full)
        lo, hi = kin.patrol_radii(arr, full)
        length = nm.hypot(full[:, 0], full[:, 1])
        d = np.linalg.norm(xy - arr.base, axis=1)
        a = arr.alpha_len
        reach = (d <= a + length + 1e-9) & (d >= np.abs(a - length) - 1e-9)
        ik[sel], ok[sel], geometric[sel] = ang[sel], good[sel], reach[sel]
        rmin[sel], rmax[sel] = lo[sel], hi[sel]
    return missing
