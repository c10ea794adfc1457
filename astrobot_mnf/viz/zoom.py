"""Zoom panels of failed robots: the robot, the neighbours that blocked it, nearby
obstacles and its missed target, drawn at true capsule width.

:class:`FieldView` is what a panel needs, built from a planned
:class:`~astrobot_mnf.coordination.outcome.FieldOutcome` (angles in rad) or from a
batch file's stored field (angles in deg, ``paths`` only with ``--keep-paths``; without
them the failed robot's final position is unknown and it is drawn at its target, said
so on the panel).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from astrobot_mnf import kinematics as kin
from astrobot_mnf.layout.model import Layout
from astrobot_mnf.viz.draw import (
    BLOCKER,
    FAILED,
    IDLE,
    PATH,
    TARGET,
    draw_capsules,
    draw_obstacles,
    draw_overview,
)

#: Zoom panels beside a ``--plot`` figure, and in a report's field figure.
MAX_PANELS = 4
MAX_REPORT_PANELS = 5


@dataclass
class FieldView:
    """One planned field as the figures draw it (angles in rad).

    ``final`` is the last configuration (``paths[-1]``), or the target configuration
    when no paths were stored (``final_known`` False).
    """

    layout: Layout
    final: np.ndarray
    target_angles: np.ndarray
    has_target: np.ndarray
    reached: np.ndarray
    failure: np.ndarray
    blocking: np.ndarray
    paths: np.ndarray | None
    final_known: bool = True

    @property
    def failed(self) -> np.ndarray:
        """Indices of the robots that missed their target."""
        return np.flatnonzero(self.has_target & ~self.reached)

    @classmethod
    def of_outcome(cls, layout: Layout, out) -> FieldView:
        """From a planned field (``FieldOutcome`` or anything with its attributes)."""
        paths = np.asarray(out.paths, float)
        n = layout.n_robots
        blocking = getattr(out, "blocking", None)
        failure = getattr(out, "failure", None)
        return cls(
            layout=layout,
            final=paths[-1],
            target_angles=np.asarray(out.target_angles, float),
            has_target=np.asarray(out.has_target, bool),
            reached=np.asarray(out.reached, bool),
            failure=np.asarray(failure if failure is not None else [""] * n, dtype=str),
            blocking=np.asarray(blocking if blocking is not None else np.full((n, 0), -1)),
            paths=paths,
        )

    @classmethod
    def of_stored(cls, layout: Layout, data: dict) -> FieldView:
        """From a batch file's field group (:meth:`Batch.field`; angles in degrees)."""
        paths = np.radians(np.asarray(data["paths"], float)) if "paths" in data else None
        target = np.radians(np.asarray(data["target_angles"], float))
        return cls(
            layout=layout,
            final=paths[-1] if paths is not None else target,
            target_angles=target,
            has_target=np.asarray(data["has_target"], bool),
            reached=np.asarray(data["reached"], bool),
            failure=np.asarray(data["failure"]).astype(str),
            blocking=np.asarray(data["blocking"]).reshape(layout.n_robots, -1),
            paths=paths,
            final_known=paths is not None,
        )

    def blockers(self, i: int) -> np.ndarray:
        """Indices of the robots that blocked robot ``i`` (from its blocker ids)."""
        ids = self.blocking[i] if self.blocking.shape[1] else np.zeros(0, int)
        ids = [int(b) for b in np.atleast_1d(ids) if b >= 0]
        return np.flatnonzero(np.isin(self.layout.arrays.ids, ids))


def zoom_panel(ax, view: FieldView, i: int) -> None:
    """Robot ``i`` (failed), its blockers, its neighbours and obstacles around it."""
    layout, arr = view.layout, view.layout.arrays
    _, rmax = kin.patrol_radii(arr)
    c = arr.base[i]
    blk = view.blockers(i)
    tgt = kin.fiber(arr, view.target_angles)
    reach = [2.2 * rmax[i], float(np.hypot(*(tgt[i] - c))) + 3.0]
    if blk.size:
        reach.append(float(np.max(np.hypot(*(arr.base[blk] - c).T) + rmax[blk])))
    half = max(reach)
    near = np.flatnonzero(np.hypot(*(arr.base - c).T) < half + rmax.max())
    for j in near:
        ax.add_patch(Circle(arr.base[j], rmax[j], fill=False, lw=0.4, color="0.85"))
    draw_obstacles(ax, layout)
    others = np.setdiff1d(near, np.concatenate([[i], blk]).astype(int))
    draw_capsules(ax, layout, view.final, others, IDLE, alpha=0.8)
    draw_capsules(ax, layout, view.final, blk, BLOCKER, alpha=0.9, zorder=4)
    faint = {} if view.final_known else {"alpha": 0.35, "hatch": "///"}
    draw_capsules(ax, layout, view.final, [i], FAILED, zorder=5, **faint)
    _fiber_track(ax, view, i)
    has = view.has_target.copy()
    has[i] = False
    sel = near[has[near]]
    ax.plot(*tgt[sel].T, "x", color=TARGET, ms=4, ls="none")
    ax.plot(*tgt[i], "o", mfc="none", color=FAILED, ms=10, mew=2, zorder=6)
    ax.plot(*tgt[i], "x", color=FAILED, ms=6, zorder=6)
    for j, color in [(i, FAILED)] + [(b, BLOCKER) for b in blk]:
        ax.annotate(
            str(int(arr.ids[j])),
            arr.base[j],
            color=color,
            fontsize=8,
            fontweight="bold",
            xytext=(3, 3),
            textcoords="offset points",
            zorder=7,
            bbox={"fc": "white", "ec": "none", "alpha": 0.75, "pad": 0.4},
        )
    ax.set_xlim(c[0] - half, c[0] + half)
    ax.set_ylim(c[1] - half, c[1] + half)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)
    reason = str(view.failure[i]) or "failed"
    by = ", ".join(str(int(arr.ids[b])) for b in blk) or "none recorded"
    head = f"robot {int(arr.ids[i])}: {reason}\nblocked by {by}"
    if not view.final_known:
        head += "\n(final position not stored: at target)"
    ax.set_title(head, fontsize=8, color=FAILED)


def _fiber_track(ax, view: FieldView, i: int) -> None:
    """The failed robot's fiber path (when the paths are known)."""
    if view.paths is None:
        return
    arr = view.layout.arrays
    step = max(1, len(view.paths) // 400)
    track = np.array([kin.fiber(arr, q)[i] for q in view.paths[::step]])
    ax.plot(*track.T, color=PATH, lw=1.0, alpha=0.8, zorder=3)


def zoom_column(fig: Figure, gs, view: FieldView, column: int) -> list:
    """One zoom panel per failed robot (up to :data:`MAX_PANELS`) down ``gs[:, column]``;
    the last says how many more failed robots there are."""
    failed = view.failed
    n = min(len(failed), gs.nrows)
    axes = []
    for k in range(n):
        ax = fig.add_subplot(gs[k, column])
        zoom_panel(ax, view, int(failed[k]))
        axes.append(ax)
    _more_note(axes[-1] if axes else None, view, n)
    return axes


def _more_note(ax, view: FieldView, shown: int) -> None:
    failed = view.failed
    more = len(failed) - shown
    if ax is None or more <= 0:
        return
    ids = [str(int(view.layout.arrays.ids[j])) for j in failed[shown : shown + 12]]
    ids += ["..."] if more > 12 else []
    rows = [", ".join(ids[k : k + 6]) for k in range(0, len(ids), 6)]
    ax.set_xlabel(f"+{more} more failed:\n" + ",\n".join(rows), color=FAILED, fontsize=8)


def failure_figure(view: FieldView, title: str) -> Figure:
    """A whole incomplete field (small, failed robots ringed) and a zoom panel per failed
    robot (up to :data:`MAX_REPORT_PANELS`, then how many more)."""
    failed = view.failed
    n = min(len(failed), MAX_REPORT_PANELS)
    cols = 3 if n >= 2 else 2
    rows = (n + 1 + cols - 1) // cols
    fig = Figure(figsize=(4.2 * cols, 4.4 * rows), dpi=100)
    gs = fig.add_gridspec(rows, cols)
    ax = fig.add_subplot(gs[0, 0])
    draw_overview(ax, view, big=True)
    ax.legend().remove()
    ax.tick_params(labelsize=6)
    ax.set_title(title, fontsize=9)
    axes = []
    for k in range(n):
        r, col = divmod(k + 1, cols)
        axes.append(fig.add_subplot(gs[r, col]))
        zoom_panel(axes[-1], view, int(failed[k]))
    _more_note(axes[-1] if axes else None, view, n)
    return fig
