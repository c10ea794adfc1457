"""Figures of layouts and planned fields (matplotlib Figure objects; no global pyplot state)."""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, PathPatch
from matplotlib.path import Path as MplPath

from astrobot_mnf import kinematics as kin
from astrobot_mnf.layout.model import Layout


def obstacle_path(layout: Layout) -> MplPath | None:
    """Every obstacle capsule of ``layout`` as one compound path (``None`` if none).

    One path draws many times faster than a collection of hundreds of patches.
    """
    caps = layout.obstacle_capsules
    parts = []
    for (p0, p1), r in zip(caps.seg, caps.radius, strict=True):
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


def draw_obstacles(ax, layout: Layout, color="tab:orange", **kw) -> None:
    """Fill every obstacle of ``layout`` on ``ax``."""
    path = obstacle_path(layout)
    if path is not None:
        ax.add_patch(PathPatch(path, facecolor=color, edgecolor="none", **kw))


def draw_arms(ax, layout: Layout, angles: np.ndarray, color="0.3", lw=None, robots=None):
    """Draw the beta-arm capsules (as thick segments) and alpha arms of ``robots``."""
    arr = layout.arrays
    idx = np.arange(layout.n_robots) if robots is None else np.asarray(robots)
    p0, p1 = kin.beta_segment(arr, angles)
    el = kin.elbow(arr, angles)
    # the capsule width in points: radius in data units converted at draw time is
    # costly; a fixed width keeps big layouts fast and readable
    lw = lw if lw is not None else (2.0 if layout.n_robots < 100 else 0.8)
    segs = np.stack([p0[idx], p1[idx]], axis=1)
    ax.add_collection(LineCollection(segs, colors=color, linewidths=lw, capstyle="round"))
    alpha = np.stack([arr.base[idx], el[idx]], axis=1)
    ax.add_collection(LineCollection(alpha, colors=color, linewidths=lw * 0.5))


def field_figure(layout: Layout, result, path_png: str, title: str = "") -> None:
    """Layout, targets, fiber paths and failed robots of a planned field.

    Parameters
    ----------
    layout : Layout
    result : FieldResult
        The planned field.
    path_png : str
        Output file.
    title : str
        Figure title.
    """
    arr = layout.arrays
    big = layout.n_robots > 600
    fig = Figure(figsize=(10, 10) if not big else (14, 14), dpi=110)
    ax = fig.subplots()
    rmin, rmax = kin.patrol_radii(arr)
    for (x, y), r in zip(arr.base, rmax, strict=True):
        ax.add_patch(Circle((x, y), r, fill=False, lw=0.2, color="0.85"))
    draw_obstacles(ax, layout)
    fib = np.stack(
        [kin.fiber(arr, q) for q in result.paths[:: max(1, len(result.paths) // 200)]], axis=0
    )
    segs = np.transpose(fib, (1, 0, 2))
    ax.add_collection(LineCollection(segs, colors="tab:blue", linewidths=0.4, alpha=0.6))
    final = result.paths[-1]
    draw_arms(ax, layout, final, color="0.35")
    tgt = kin.fiber(arr, result.target_angles)[result.has_target]
    ax.plot(tgt[:, 0], tgt[:, 1], "x", color="tab:green", ms=3 if big else 5, label="target")
    failed = np.flatnonzero(result.has_target & ~result.reached)
    if failed.size:
        draw_arms(ax, layout, final, color="tab:red", lw=2.5, robots=failed)
        ax.plot(
            *kin.fiber(arr, result.target_angles)[failed].T,
            "o",
            mfc="none",
            color="tab:red",
            ms=8,
            label="missed target",
        )
        for i in failed:
            ax.annotate(str(int(arr.ids[i])), arr.base[i], color="tab:red", fontsize=7)
    ax.plot(arr.base[:, 0], arr.base[:, 1], ".", color="k", ms=1.5)
    pad = float(rmax.max())
    ax.set_xlim(arr.base[:, 0].min() - pad, arr.base[:, 0].max() + pad)
    ax.set_ylim(arr.base[:, 1].min() - pad, arr.base[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    n_t = int(result.has_target.sum())
    ax.set_title(
        title
        or f"{layout.name}: {int(result.reached.sum())}/{n_t} targets reached, "
        f"{result.steps} steps, {result.collisions} collisions"
    )
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path_png)
