"""Mock survey catalogs: science, sky and standard targets with classes and visits.

For tests, examples and the benchmark: positions uniform over the layout's disc
(:func:`~astrobot_mnf.assignment.catalog.random_catalog`), each row given a type
and fiber from a mix, a priority class and a number of visits.
"""

from __future__ import annotations

import numpy as np

from astrobot_mnf import seeds
from astrobot_mnf.assignment.catalog import Catalog, random_catalog

#: The SDSS-V mix of the acceptance test: (fraction, type, fiber).
SDSS_V_MIX = (
    (0.70, "science", "boss"),
    (0.20, "science", "apogee"),
    (0.05, "sky", "boss"),
    (0.05, "standard", "boss"),
)
#: A mix for layouts without named fibers.
PLAIN_MIX = ((0.90, "science", ""), (0.05, "sky", ""), (0.05, "standard", ""))


def survey_catalog(
    layout,
    n: int,
    seed: int,
    mix=None,
    priorities: int = 3,
    max_visits: int = 3,
    radius: float | None = None,
) -> Catalog:
    """``n`` targets: positions, types and fibers by ``mix``, classes and visits at random.

    Parameters
    ----------
    layout : Layout
    n : int
        Number of targets.
    seed : int
    mix : sequence of (fraction, type, fiber), optional
        :data:`SDSS_V_MIX` when the layout has a ``boss`` fiber, else :data:`PLAIN_MIX`;
        the fractions are rounded to counts (the last entry takes the rest).
    priorities : int
        Science targets get classes ``0 .. priorities - 1`` uniformly; calibration
        targets class 0.
    max_visits : int
        Science targets need ``1 .. max_visits`` visits uniformly; calibration targets 1.
    radius : float, optional
        Disc radius (mm).
    """
    if mix is None:
        mix = SDSS_V_MIX if "boss" in layout.fiber_names else PLAIN_MIX
    base = random_catalog(layout, n, seed, weights=(1, 3), radius=radius)
    rng = seeds.generator(seeds.generator(seed).integers(2**62))
    counts = [int(round(f * n)) for f, _, _ in mix[:-1]]
    counts.append(n - sum(counts))
    kind = np.repeat([t for _, t, _ in mix], counts).astype(object)
    fiber = np.repeat([f for _, _, f in mix], counts).astype(object)
    order = rng.permutation(n)
    kind, fiber = kind[order], fiber[order]
    science = kind == "science"
    priority = np.where(science, rng.integers(0, priorities, n), 0)
    visits = np.where(science, rng.integers(1, max_visits + 1, n), 1)
    return Catalog.from_arrays(
        base.ids, base.xy, base.weight, fiber, f"survey mock n={n} seed={seed}",
        type=kind, priority=priority, visits=visits,
    )  # fmt: skip


def on_sky(catalog: Catalog, layout, center, position_angle: float = 0.0) -> Catalog:
    """``catalog`` as an RA/Dec catalog: its focal-plane points seen from ``center`` (deg).

    The inverse of :func:`~astrobot_mnf.assignment.sky.project_catalog` with the
    layout's plate scale and distortion.
    """
    from dataclasses import replace

    from astrobot_mnf.assignment.sky import deproject

    radec = deproject(catalog.xy, center, position_angle, layout.plate_scale, layout.distortion)
    return replace(catalog, xy=np.full_like(catalog.xy, np.nan), radec=radec)
