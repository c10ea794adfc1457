"""Drawing primitives of field figures: colours, obstacles, arms, capsules, the overview.

Colours every field figure, zoom panel and animation frame shares: failed robots
(:data:`FAILED`) use a colour no other element uses, so they are the first thing one
sees on a 500-robot figure; fiducials and GFAs are a muted :data:`OBSTACLE`.
"""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.patches import Circle, PathPatch
from matplotlib.path import Path as MplPath

from astrobot_mnf import kinematics as kin
from astrobot_mnf.layout.model import Layout

#: Failed robots, their missed targets and labels: nothing else is drawn in it.
FAILED = "tab:red"
#: The neighbours that blocked a failed robot (zoom panels).
BLOCKER = "tab:purple"
#: Fiducials and GFAs: a warm grey, far from the failure colour.
OBSTACLE = "#a89f91"
REACHED, IDLE, TARGET, PATH = "0.35", "0.6", "tab:green", "tab:blue"


def capsule_path(seg: np.ndarray, radius: np.ndarray) -> MplPath | None:
    """Capsules ``seg`` (K, 2, 2) of ``radius`` (K,) as one compound path (``None`` if none).

    One path draws many times faster than a collection of hundreds of patches.
    """
    parts = []
    for (p0, p1), r in zip(np.asarray(seg, float), np.asarray(radius, float), strict=True):
        if not np.isfinite(r):
            continue
        d = p1 - p0
        length = float(np.hypot(*d))
        if length == 0:
            parts.append(MplPath.circle(p0, r))
            continue
        # a stadium: two half circles joined along the segment
        start = np.arctan2(d[1], d[0]) + np.pi / 2
        t = start + np.linspace(0.0, np.pi, 17)
        ring = np.concatenate(
            [p0 + r * np.c_[np.cos(t), np.sin(t)], p1 - r * np.c_[np.cos(t), np.sin(t)]]
        )
        parts.append(MplPath(np.vstack([ring, ring[:1]]), closed=True))
    return MplPath.make_compound_path(*parts) if parts else None


def obstacle_path(layout: Layout) -> MplPath | None:
    """Every obstacle capsule of ``layout`` as one compound path (``None`` if none)."""
    caps = layout.obstacle_capsules
    return capsule_path(caps.seg, caps.radius)


def draw_obstacles(ax, layout: Layout, color=OBSTACLE, **kw) -> None:
    """Fill every obstacle of ``layout`` on ``ax``."""
    path = obstacle_path(layout)
    if path is not None:
        ax.add_patch(PathPatch(path, facecolor=color, edgecolor="none", **kw))


def field_extent(layout: Layout, points=None, pad: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Lower-left and upper-right corners that hold every robot's patrol disc, every
    obstacle capsule (segment plus radius) and ``points`` (M, 2), plus ``pad`` mm."""
    arr = layout.arrays
    _, rmax = kin.patrol_radii(arr)
    lo = [arr.base - rmax[:, None]]
    hi = [arr.base + rmax[:, None]]
    caps = layout.obstacle_capsules
    if len(caps.radius):
        r = np.asarray(caps.radius, float)[:, None]
        lo.append(np.asarray(caps.seg, float).min(axis=1) - r)
        hi.append(np.asarray(caps.seg, float).max(axis=1) + r)
    if points is not None and len(points):
        pts = np.asarray(points, float).reshape(-1, 2)
        pts = pts[np.isfinite(pts).all(axis=1)]
        lo.append(pts)
        hi.append(pts)
    return np.vstack(lo).min(axis=0) - pad, np.vstack(hi).max(axis=0) + pad


def draw_arms(ax, layout: Layout, angles: np.ndarray, color="0.3", lw=None, robots=None, **kw):
    """Draw the beta-arm capsules (as thick segments) and alpha arms of ``robots``."""
    arr = layout.arrays
    idx = np.arange(layout.n_robots) if robots is None else np.asarray(robots)
    p0, p1 = kin.beta_segment(arr, angles)
    el = kin.elbow(arr, angles)
    # the capsule width in points: radius in data units converted at draw time is
    # costly; a fixed width keeps big layouts fast and readable
    lw = lw if lw is not None else (2.0 if layout.n_robots < 100 else 0.8)
    segs = np.stack([p0[idx], p1[idx]], axis=1)
    ax.add_collection(LineCollection(segs, colors=color, linewidths=lw, capstyle="round", **kw))
    alpha = np.stack([arr.base[idx], el[idx]], axis=1)
    ax.add_collection(LineCollection(alpha, colors=color, linewidths=lw * 0.5, **kw))


def draw_capsules(ax, layout: Layout, angles: np.ndarray, robots, color, **kw) -> None:
    """Beta-arm capsules of ``robots`` at their true width, and their alpha arms."""
    arr = layout.arrays
    idx = np.asarray(robots, dtype=int)
    if not idx.size:
        return
    p0, p1 = kin.beta_segment(arr, angles)
    path = capsule_path(np.stack([p0[idx], p1[idx]], axis=1), arr.beta_capsule[idx, 2])
    if path is not None:
        ax.add_patch(PathPatch(path, facecolor=color, edgecolor="none", **kw))
    el = kin.elbow(arr, angles)
    alpha = np.stack([arr.base[idx], el[idx]], axis=1)
    ax.add_collection(LineCollection(alpha, colors=color, linewidths=1.5, **kw))


def draw_overview(ax, view, big: bool) -> None:
    """The whole field: patrol discs, obstacles, paths, arms, targets, failures ringed."""
    layout, arr = view.layout, view.layout.arrays
    _, rmax = kin.patrol_radii(arr)
    for (x, y), r in zip(arr.base, rmax, strict=True):
        ax.add_patch(Circle((x, y), r, fill=False, lw=0.2, color="0.85"))
    draw_obstacles(ax, layout, label="fiducial / GFA")
    if view.paths is not None:
        fib = np.stack(
            [kin.fiber(arr, q) for q in view.paths[:: max(1, len(view.paths) // 200)]], axis=0
        )
        segs = np.transpose(fib, (1, 0, 2))
        ax.add_collection(LineCollection(segs, colors=PATH, linewidths=0.4, alpha=0.6))
    failed = view.failed
    ok = np.setdiff1d(np.arange(layout.n_robots), failed)
    draw_arms(ax, layout, view.final, color=REACHED, robots=ok)
    tgt = kin.fiber(arr, view.target_angles)
    good = view.has_target.copy()
    good[failed] = False
    ax.plot(*tgt[good].T, "x", color=TARGET, ms=3 if big else 5, ls="none", label="target")
    ax.plot(arr.base[:, 0], arr.base[:, 1], ".", color="k", ms=1.5)
    if failed.size:
        draw_arms(ax, layout, view.final, color=FAILED, lw=3.0, robots=failed, zorder=5)
        ax.plot(
            *tgt[failed].T,
            "o",
            mfc="none",
            color=FAILED,
            ms=8,
            ls="none",
            zorder=5,
            label="missed target",
        )
        # a ring of fixed size on screen: as visible on 30,000 robots as on 19
        ax.plot(
            *arr.base[failed].T,
            "o",
            ms=22,
            mfc="none",
            mec=FAILED,
            mew=2.2,
            ls="none",
            zorder=6,
            label="failed robot",
        )
        for i in failed[:12]:  # beyond a dozen the zoom panels and the title carry the ids
            ax.annotate(
                str(int(arr.ids[i])),
                arr.base[i],
                xytext=(9, 9),
                textcoords="offset points",
                color=FAILED,
                fontsize=8,
                fontweight="bold",
                zorder=7,
            )
    lo, hi = field_extent(layout, tgt[view.has_target])
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
