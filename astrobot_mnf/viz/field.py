"""Figures of planned fields (matplotlib Figure objects; no global pyplot state).

The overview of the whole field (:func:`astrobot_mnf.viz.draw.draw_overview`) with a
zoom panel per failed robot (:mod:`astrobot_mnf.viz.zoom`) beside it.
"""

from __future__ import annotations

from matplotlib.figure import Figure

from astrobot_mnf.atomic import save_figure_atomic
from astrobot_mnf.layout.model import Layout
from astrobot_mnf.viz.draw import draw_overview
from astrobot_mnf.viz.zoom import MAX_PANELS, FieldView, zoom_column


def field_figure(layout: Layout, result, path_png: str, title: str = "") -> None:
    """Layout, targets, fiber paths and failed robots of a planned field, with a zoom
    panel per failed robot (up to :data:`~astrobot_mnf.viz.zoom.MAX_PANELS`).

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
    fig = draw_field(layout, result, title)
    save_figure_atomic(fig, path_png)


def draw_field(layout: Layout, result, title: str = "") -> Figure:
    """The figure :func:`field_figure` writes (see there)."""
    view = FieldView.of_outcome(layout, result)
    failed = view.failed
    big = layout.n_robots > 600
    side = 10 if not big else 14
    n_zoom = min(len(failed), MAX_PANELS)
    fig = Figure(figsize=(side * (1.36 if n_zoom else 1.0), side), dpi=110)
    if n_zoom:
        gs = fig.add_gridspec(n_zoom, 2, width_ratios=(3.0, 1.0))
        ax = fig.add_subplot(gs[:, 0])
    else:
        gs, ax = None, fig.add_subplot()
    draw_overview(ax, view, big)
    n_t = int(view.has_target.sum())
    ax.set_title(
        title
        or f"{layout.name}: {int(view.reached.sum())}/{n_t} targets reached, "
        f"{result.steps} steps, {result.collisions} collisions"
        + (f", {len(failed)} FAILED (red)" if len(failed) else "")
    )
    if n_zoom:
        zoom_column(fig, gs, view, column=1)
    fig.tight_layout()
    return fig
