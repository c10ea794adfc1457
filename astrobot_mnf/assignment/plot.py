"""Figures of an assignment (``matplotlib.figure.Figure``: no pyplot global state)."""

from __future__ import annotations

import numpy as np

from astrobot_mnf import kinematics as kin
from astrobot_mnf.atomic import save_figure_atomic

#: Colours of idle robots by reason.
IDLE_COLOURS = {
    "no_reachable_target": "0.6",
    "obstacles": "tab:orange",
    "given_up": "tab:red",
    "targets_taken": "tab:purple",
    "all_conflicting": "tab:brown",
    "unexplained": "magenta",
    "offline": "black",
}


def assignment_figure(result, path_png: str | None = None):
    """Catalog, chosen robot configurations and idle robots (coloured by reason).

    Parameters
    ----------
    result : AssignResult
    path_png : str, optional
        Write the figure there.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    p = result.problem
    c = p.cands
    layout = p.model.layout
    arr = layout.arrays
    fig = Figure(figsize=(10, 10), dpi=110)
    ax = fig.add_subplot()
    ax.scatter(*p.catalog.xy.T, s=2, c="0.8", lw=0, label=f"catalog ({len(p.catalog)})")
    angles = arr.parked.copy()
    angles[c.robot[result.choice]] = c.angles[result.choice]
    p0, p1 = kin.beta_segment(arr, angles)
    el = kin.elbow(arr, angles)
    busy = np.zeros(p.n_robots, bool)
    busy[c.robot[result.choice]] = True
    lw = 1.5 if p.n_robots < 600 else 0.5
    for mask, colour in ((busy, "tab:blue"), (~busy, "0.5")):
        ax.add_collection(
            LineCollection(np.stack([p0[mask], p1[mask]], 1), colors=colour, linewidths=lw)
        )
        ax.add_collection(
            LineCollection(np.stack([arr.base[mask], el[mask]], 1), colors=colour, linewidths=lw)
        )
    w = c.weight[result.choice]
    xy = p.catalog.xy[c.target[result.choice]]
    sc = ax.scatter(*xy.T, s=8, c=w, cmap="viridis", zorder=3, label="assigned")
    fig.colorbar(sc, ax=ax, shrink=0.6, label="weight")
    for reason, colour in IDLE_COLOURS.items():
        sel = result.idle == reason
        if sel.any():
            ax.scatter(*arr.base[sel].T, s=25, marker="x", c=colour, label=f"idle: {reason}")
    fxy = layout.obstacle_capsules.seg.mean(axis=1)
    if len(fxy):
        ax.scatter(*fxy.T, s=6, c="tab:orange", marker="s", label="obstacles")
    s = result.summary()
    comp = s["planned_completeness"]
    ax.set_title(
        f"{layout.name or 'layout'}: {s['assigned']} assigned of {s['catalog']} "
        f"(weight {s['weight']:g}, bound {s['weight_upper_bound']:.6g}, {s['method']})"
        + (f", planned {comp:.1%}" if comp is not None else "")
    )
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.legend(loc="upper right", fontsize=7, markerscale=1.5)
    if path_png:
        save_figure_atomic(fig, path_png)
    return fig
