"""Random target fields: fiber positions uniform over each robot's patrol area."""

from __future__ import annotations

import numpy as np

from astrobot_mnf import kinematics as kin
from astrobot_mnf import numerics as nm
from astrobot_mnf import seeds
from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.collision.pairs import robots_in_collision
from astrobot_mnf.errors import InputError
from astrobot_mnf.targets.io import Targets


def random_targets(
    model: CollisionModel, seed: int, fraction: float = 1.0, max_rounds: int = 200
) -> Targets:
    """A random, collision-free field.

    Each online robot (a ``fraction`` of them, chosen at random) gets a fiber
    position drawn uniformly over the area of its patrol annulus (radius with
    density proportional to r, angle uniform) on the elbow branch its joint limits
    allow. Robots whose targets collide — with each other, fixed obstacles or the field
    boundary — or lie in one of their forbidden joint regions draw again, all of them
    at once, until the field is clean; a robot still colliding after ``max_rounds``
    draws gets no target.

    Parameters
    ----------
    model : CollisionModel
        Collision model of the layout.
    seed : int
        Seed of the random generator: the same seed gives the same field.
    fraction : float
        Fraction of online robots that get a target, in (0, 1].
    max_rounds : int
        Redraw rounds before giving up on a robot.

    Returns
    -------
    Targets
        Targets given as x/y (mm), sorted by robot id.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed: must be an integer >= 0, got {seed!r}")
    if not 0.0 < fraction <= 1.0:
        raise InputError(f"fraction: must be in (0, 1], got {fraction!r}")
    rng = seeds.field_stream(int(seed), seeds.TARGETS)
    arr = model.arrays
    n = len(arr.ids)
    online = np.flatnonzero(~arr.offline)
    chosen = np.zeros(n, dtype=bool)
    k = int(round(fraction * online.size))
    chosen[rng.permutation(online)[:k] if fraction < 1.0 else online] = True
    rmin, rmax = kin.patrol_radii(arr)
    angles = arr.parked.copy()
    redraw = chosen.copy()
    regions = model.layout.joint_regions
    for _ in range(max_rounds):
        idx = np.flatnonzero(redraw)
        if not idx.size:
            break
        # inverse-CDF of p(r) ~ r on [rmin, rmax]; a few tries per round for joint limits
        r = np.sqrt(rng.uniform(rmin[idx] ** 2, rmax[idx] ** 2))
        t = rng.uniform(0.0, 2 * np.pi, idx.size)
        xy = arr.base.copy()
        xy[idx] = arr.base[idx] + r[:, None] * np.stack(nm.sincos(t)[::-1], axis=1)
        ik, ok = kin.inverse(arr, xy)
        good = idx[ok[idx]]
        angles[good] = ik[good]
        pending = idx[~ok[idx]]
        redraw[:] = False
        redraw[pending] = True
        redraw |= robots_in_collision(model, angles) & chosen
        if len(regions):  # never inside a forbidden joint region (the parked angles are not)
            redraw[regions.robot[regions.inside(angles)]] = True
        angles[redraw] = arr.parked[redraw]
    has = chosen & ~redraw
    idx = np.flatnonzero(has)
    xy = kin.fiber(arr, angles)[idx]
    return Targets(
        robot_ids=arr.ids[idx].copy(),
        xy=xy,
        angles=np.full((idx.size, 2), np.nan),
        layout_name=model.layout.name,
        seed=int(seed),
        layout_robots=model.n_robots,
    )
