"""Run the SDSS-V planner kaiju on this toolkit's layouts: frames, grids, fields, paths.

kaiju (``sdss-kaiju`` 1.4.1, BSD-3, C++ with pybind11) is not a dependency and none of
its code lives in this repository: build its extension outside the tree (see
``docs/performance.md``, "Versus kaiju") and point :func:`load_kaiju` at that folder.
Only the compiled ``cKaiju`` module is used (kaiju's Python wrapper needs coordio,
fitsio and more).

Frames. kaiju places robot ``k`` with three unit vectors: its local ("tangent") x axis
``iHat``, y axis ``jHat`` and normal ``kHat``, in wok (focal-plane) coordinates. A
robot's alpha arm points along ``cos(alpha) iHat + sin(alpha) jHat``, so with kaiju's
default frame (``iHat = (0, -1, 0)``, ``jHat = (1, 0, 0)``) alpha = 0 points to -y. In
this toolkit the alpha arm points along the world angle ``orientation + alpha``. Both
measure alpha counter-clockwise, so the two conventions differ by a constant:

    alpha_ours = alpha_kaiju + atan2(iHat_y, iHat_x) - orientation      (beta is the same)

The benchmark builds each kaiju robot with the frame of its orientation
(:func:`kaiju_frame`), which makes the offset zero: both planners then see the same
robots, targets and fold (alpha 0, beta 180) in the same numbers. The conversion
functions below handle any frame, and the tests check them against kaiju's own
forward kinematics (re-implemented in :func:`kaiju_fiber_xy`, and against the compiled
module when it is importable).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from astrobot_mnf.errors import InputError

#: kaiju's default robot frame (``kaiju.robotGrid``, from coordio): alpha = 0 is -y.
KAIJU_DEFAULT_IHAT = (0.0, -1.0, 0.0)
KAIJU_DEFAULT_JHAT = (1.0, 0.0, 0.0)
KHAT = (0.0, 0.0, 1.0)

BUILD_HINT = (
    "build it with: bash ../shared/peers/build_kaiju.sh .venv/bin/python DIR "
    "(sdss-kaiju 1.4.1 from its sdist), then pass --kaiju-path DIR or set KAIJU_PATH"
)


def load_kaiju(path) -> tuple[object | None, str]:
    """Import the compiled ``cKaiju`` module from the folder ``path`` only.

    Parameters
    ----------
    path : str or Path
        Folder holding ``cKaiju<EXT_SUFFIX>`` (what ``build_kaiju.sh`` writes).

    Returns
    -------
    module or None, str
        The module and the file it came from, or ``None`` and why it could not be
        imported (never raises).
    """
    folder = Path(path)
    if not folder.is_dir():
        return None, f"kaiju not found: {folder} is not a directory; {BUILD_HINT}"
    libs = [folder / f"cKaiju{s}" for s in importlib.machinery.EXTENSION_SUFFIXES]
    libs = [p for p in libs if p.is_file()]
    if not libs:
        return None, f"kaiju not found: no cKaiju extension for this Python in {folder}"
    try:
        spec = importlib.util.spec_from_file_location("cKaiju", libs[0])
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except (ImportError, OSError) as exc:
        return None, f"cannot import cKaiju from {libs[0]}: {exc}"
    return module, str(libs[0])


def kaiju_frame(orientation: float) -> tuple[tuple, tuple]:
    """``(iHat, jHat)`` of a kaiju robot whose alpha equals ours at ``orientation`` (rad)."""
    c, s = math.cos(orientation), math.sin(orientation)
    return (c, s, 0.0), (-s, c, 0.0)


def alpha_offset_deg(ihat, orientation) -> np.ndarray:
    """``alpha_ours - alpha_kaiju`` (deg) for robots of frame ``ihat`` and ``orientation``."""
    ihat = np.asarray(ihat, dtype=float)
    return np.degrees(np.arctan2(ihat[..., 1], ihat[..., 0]) - np.asarray(orientation, float))


def kaiju_to_ours(alpha_deg, beta_deg, ihat, orientation) -> np.ndarray:
    """kaiju joint angles (deg) to ours: ``(N, 2)`` ``(alpha, beta)`` in rad.

    Alpha is wrapped into ``[0, 360)`` deg, the alpha range of both planners.
    """
    alpha = np.mod(np.asarray(alpha_deg, float) + alpha_offset_deg(ihat, orientation), 360.0)
    beta = np.broadcast_to(np.asarray(beta_deg, float), alpha.shape)
    return np.radians(np.stack([alpha, beta], axis=-1))


def kaiju_path_to_ours(path_deg, ihat, orientation) -> np.ndarray:
    """A kaiju path ``(T, N, 2)`` deg to ours (rad), continuous in time.

    Each robot's offset multiple of 360 deg is fixed by its first sample, so a path
    that touches alpha = 360 (kaiju's upper limit, like ours) is not folded back to 0.
    """
    path = np.asarray(path_deg, float)
    alpha = path[..., 0] + alpha_offset_deg(ihat, orientation)
    alpha = alpha - 360.0 * np.floor(alpha[:1] / 360.0)
    return np.radians(np.stack([alpha, path[..., 1]], axis=-1))


def ours_to_kaiju(angles, ihat, orientation) -> tuple[np.ndarray, np.ndarray]:
    """Our ``(N, 2)`` angles (rad) to kaiju's ``(alpha_deg, beta_deg)``, alpha in [0, 360)."""
    deg = np.degrees(np.asarray(angles, float))
    alpha = np.mod(deg[..., 0] - alpha_offset_deg(ihat, orientation), 360.0)
    return alpha, deg[..., 1]


def kaiju_fiber_xy(alpha_deg, beta_deg, base, ihat, jhat, alpha_len, beta_xy) -> np.ndarray:
    """Wok x/y (mm) of a point on the beta arm, by kaiju's formulas (``conv.cpp``).

    ``positionerToTangent`` then ``tangentToWok`` with no angle offsets, no
    calibration offsets, a flat wok (``kHat`` = z, element height 0) and scale 1.
    ``beta_xy`` is the point in beta-arm coordinates (kaiju's ``metBetaXY``).
    Every argument broadcasts over robots.
    """
    a = np.radians(np.asarray(alpha_deg, float))
    b = np.radians(np.asarray(beta_deg, float))
    beta_xy = np.asarray(beta_xy, float)
    theta_bac = np.arctan2(beta_xy[..., 1], beta_xy[..., 0])
    r_bac = np.hypot(beta_xy[..., 0], beta_xy[..., 1])
    tx = alpha_len * np.cos(a) + r_bac * np.cos(a + b + theta_bac)
    ty = alpha_len * np.sin(a) + r_bac * np.sin(a + b + theta_bac)
    ihat, jhat = np.asarray(ihat, float), np.asarray(jhat, float)
    return (
        np.asarray(base, float)[..., :2]
        + tx[..., None] * ihat[..., :2]
        + ty[..., None] * jhat[..., :2]
    )


@dataclass(frozen=True)
class KaijuSettings:
    """How kaiju is run (kaiju's own defaults unless stated).

    Attributes
    ----------
    ang_step : float
        Step of both joints (deg); DESIGN.md section 7 measured kaiju at 1 degree.
    epsilon : float
        Path-simplification tolerance (kaiju's Python default ``2.2 * ang_step``;
        unused here: the rough paths are compared, no smoothing is run).
    greed, phobia : float
        ``pathGenMDP`` parameters (the values of kaiju's own tests).
    """

    ang_step: float = 1.0
    epsilon: float = 2.2
    greed: float = 0.8
    phobia: float = 0.2


#: kaiju planners: ``greedy`` is ``pathGenGreedy()`` as kaiju defaults it (a deadlocked
#: field runs to the step limit, 1000 deg / ``ang_step``); ``greedy-stop`` is
#: ``pathGenGreedy(stopIfDeadlock=True)`` (stops once no robot's score fell 1 % in
#: 10 steps); ``mdp`` is ``pathGenMDP(greed, phobia)``.
MODES = ("greedy", "greedy-stop", "mdp")


def c_seed(seed: int) -> int:
    """The seed handed to kaiju for field ``seed``: ``seed + 1``.

    kaiju seeds C ``rand`` with ``srand(seed)``, and glibc treats ``srand(0)`` as
    ``srand(1)``: fields 0 and 1 would draw the same targets.
    """
    seed = int(seed)
    if seed < 0:
        raise InputError(f"seed: must be >= 0, got {seed}")
    return seed + 1


def check_layout(layout) -> None:
    """Raise InputError for what kaiju cannot model the same way as this toolkit."""
    if layout.field_radius is not None:
        raise InputError(f"layout {layout.name!r}: kaiju has no field boundary")
    if layout.arrays.has_alpha_capsule.any():
        raise InputError(f"layout {layout.name!r}: kaiju has no alpha-arm collision shape")
    if layout.arrays.offline.any():
        raise InputError(f"layout {layout.name!r}: offline robots are not benchmarked")
    if np.any(layout.arrays.beta_capsule[:, 0] < 0):
        raise InputError(f"layout {layout.name!r}: a beta capsule starts behind the elbow")


def build_grid(ck, layout, seed: int, settings: KaijuSettings):
    """A kaiju ``RobotGrid`` with the robots and fiducials of ``layout`` (initialised).

    Each robot gets the frame of its orientation, its alpha length, its fiber at
    ``beta_len`` on the beta axis (as the metrology, BOSS and APOGEE fiber alike), the
    beta collision segment of its capsule and the capsule radius as collision buffer;
    each disc obstacle becomes a kaiju fiducial and each segment obstacle a kaiju GFA,
    with its radius as collision buffer. The grid seeds the C library's
    ``srand`` with :func:`c_seed` of ``seed``.
    """
    check_layout(layout)
    grid = ck.RobotGrid(settings.ang_step, settings.epsilon, c_seed(seed))
    for r in layout.robots:
        ihat, jhat = kaiju_frame(r.orientation)
        fiber = [r.beta_len, 0.0]
        cap = r.beta_collision
        grid.addRobot(
            r.id, r.hole or str(r.id), [r.x, r.y, 0.0], list(ihat), list(jhat), list(KHAT),
            [0.0, 0.0, 0.0], r.alpha_len, 0.0, 0.0, 0.0, 1.0, fiber, fiber, fiber,
            [[cap.start, 0.0], [cap.end, 0.0]], True, cap.radius, False,
        )  # fmt: skip
    for o in layout.obstacles:
        for x0, y0, x1, y1, rad in o.capsules:
            if (x0, y0) == (x1, y1):
                grid.addFiducial(o.id, [x0, y0, 0.0], rad)
            else:  # kaiju's own GFA obstacle: a collision segment with a buffer
                grid.addGFA(o.id, [[x0, y0, 0.0], [x1, y1, 0.0]], rad)
    grid.initGrid()
    return grid


def draw_targets(ck, layout, seed: int, settings: KaijuSettings) -> np.ndarray:
    """A random collision-free field by kaiju's generator: ``(N, 2)`` kaiju (alpha, beta) deg.

    ``setXYUniform`` on every robot (fiber uniform over its patrol annulus) then
    ``decollideGrid`` (re-draws colliding robots until none collides), seeded.
    Rows follow ``layout.robots``.
    """
    grid = build_grid(ck, layout, seed, settings)
    robots = grid.robotDict  # pybind copies the map on every access: read it once
    for rid in layout.arrays.ids.tolist():
        robots[rid].setXYUniform()
    grid.decollideGrid()
    return np.array([[robots[rid].alpha, robots[rid].beta] for rid in layout.arrays.ids.tolist()])


def fold_kaiju(layout) -> np.ndarray:
    """The fold of every robot in kaiju's angles, ``(N, 2)`` deg."""
    arr = layout.arrays
    ihat = np.array([kaiju_frame(o)[0] for o in arr.orientation.tolist()])
    a, b = ours_to_kaiju(arr.parked, ihat, arr.orientation)
    return np.stack([a, b], axis=1)


def plan_kaiju(ck, layout, start_deg, mode: str, seed: int, settings: KaijuSettings) -> dict:
    """Plan kaiju's way: from the targets ``start_deg`` to the fold (``mode`` in :data:`MODES`).

    Returns
    -------
    dict
        ``wall_s`` and ``cpu_s`` (process CPU time) of the ``pathGen*`` call,
        ``did_fail``, ``n_steps``, ``collisions_end`` (kaiju's ``getNCollisions``
        after planning), ``at_fold`` (bool ``(N,)``) and ``path_deg`` (``(T, N, 2)``
        kaiju angles, step 0 first).
    """
    grid = build_grid(ck, layout, seed, settings)
    robots = grid.robotDict
    ids = layout.arrays.ids.tolist()
    fold = fold_kaiju(layout)
    for k, rid in enumerate(ids):
        robots[rid].setAlphaBeta(float(start_deg[k, 0]), float(start_deg[k, 1]))
        robots[rid].setDestinationAlphaBeta(float(fold[k, 0]), float(fold[k, 1]))
    if mode not in MODES:
        raise InputError(f"mode: expected one of {', '.join(MODES)}, got {mode!r}")
    t0, c0 = time.perf_counter(), time.process_time()
    if mode == "mdp":
        grid.pathGenMDP(settings.greed, settings.phobia)
    else:
        grid.pathGenGreedy(mode == "greedy-stop")
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    # read after the timed call; pybind converts each robot's path to a list
    alpha = np.array([[p[1] for p in robots[rid].alphaPath] for rid in ids])  # (N, T)
    beta = np.array([[p[1] for p in robots[rid].betaPath] for rid in ids])
    path = np.stack([alpha.T, beta.T], axis=-1)
    final = np.array([[robots[rid].alpha, robots[rid].beta] for rid in ids])
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "did_fail": bool(grid.didFail),
        "n_steps": int(grid.nSteps),
        "collisions_end": int(grid.getNCollisions()),
        "at_fold": np.all(np.abs(final - fold) < 1e-9, axis=1),
        "path_deg": path,
    }
