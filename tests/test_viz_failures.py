"""Failed robots are the most visible thing on every figure: ``--plot``, the animation and
the batch report's per-field figure (issue 25, item 7)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from PIL import Image

from astrobot_mnf.viz import animate as anim
from astrobot_mnf.viz import draw as vd
from astrobot_mnf.viz import field as vf
from astrobot_mnf.viz.report import make_report
from astrobot_mnf.viz.zoom import MAX_PANELS
from tests.test_report import _batch, _record


def _outcome(layout, failed=(2,), steps=6):
    """A fake plan: every robot turns from its fold; ``failed`` miss, blocked by the next."""
    arr = layout.arrays
    n = layout.n_robots
    t = np.linspace(0.0, 1.0, steps + 1)[:, None]
    paths = np.repeat(arr.fold[None], steps + 1, axis=0)
    paths[:, :, 0] = arr.fold[:, 0] + t * (np.pi / 2)
    paths[:, :, 1] = arr.fold[:, 1] - t * 1.5
    reached = np.ones(n, bool)
    reached[list(failed)] = False
    blocking = np.full((n, 3), -1, np.int64)
    failure = np.full(n, "", dtype=object)
    for i in failed:
        blocking[i, :2] = arr.ids[(i + 1) % n], arr.ids[(i + 2) % n]
        failure[i] = "deadlock"
    return SimpleNamespace(
        paths=paths,
        reached=reached,
        has_target=np.ones(n, bool),
        target_angles=paths[-1],
        dt=0.05,
        steps=steps,
        collisions=0,
        failure=failure,
        blocking=blocking,
    )


def _pixels(png, color, tol=30) -> int:
    """Pixels of ``png`` within ``tol`` (per channel, 0-255) of ``color``."""
    with Image.open(png) as im:
        rgb = np.asarray(im.convert("RGB")).astype(int)
    want = np.array(to_rgb(color)) * 255
    return int((np.abs(rgb - want) <= tol).all(axis=2).sum())


def test_failed_colour_is_used_by_nothing_else():
    others = [vd.BLOCKER, vd.OBSTACLE, vd.REACHED, vd.IDLE, vd.TARGET, vd.PATH, "tab:orange"]
    red = np.array(to_rgb(vd.FAILED))
    for c in others:
        assert np.abs(red - np.array(to_rgb(c))).max() > 0.25, c
    assert anim._FAILED == vd.FAILED and vd.OBSTACLE != "tab:orange"


@pytest.mark.parametrize("name", ["sdss_layout", "demo_layout"])
def test_axes_hold_every_obstacle_and_robot(name, request):
    layout = request.getfixturevalue(name)
    fig = vf.draw_field(layout, _outcome(layout))
    ax = fig.axes[0]
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    caps = layout.obstacle_capsules
    assert len(caps.radius) > 0
    r = caps.radius[:, None]
    lo, hi = caps.seg.min(axis=1) - r, caps.seg.max(axis=1) + r
    assert (lo[:, 0] >= x0).all() and (hi[:, 0] <= x1).all()
    assert (lo[:, 1] >= y0).all() and (hi[:, 1] <= y1).all()
    base = layout.arrays.base
    assert (base[:, 0] > x0).all() and (base[:, 0] < x1).all()
    assert (base[:, 1] > y0).all() and (base[:, 1] < y1).all()


def test_plot_shows_failures_in_red_with_a_zoom_panel_each(tmp_path, sdss_layout):
    out = _outcome(sdss_layout, failed=(40, 300))
    png = tmp_path / "f.png"
    fig = vf.draw_field(sdss_layout, out)  # what field_figure writes
    fig.savefig(png)
    assert _pixels(png, vd.FAILED) > 400  # rings, arms, missed targets: not a tiny bar
    assert len(fig.axes) == 3  # the field and one zoom per failed robot
    zoom = fig.axes[1]
    assert "robot" in zoom.get_title() and "blocked by" in zoom.get_title()
    ids = sdss_layout.arrays.ids
    assert str(int(ids[41])) in zoom.get_title() and str(int(ids[42])) in zoom.get_title()
    (x0, x1), (y0, y1) = zoom.get_xlim(), zoom.get_ylim()
    bx, by = sdss_layout.arrays.base[40]
    assert x0 < bx < x1 and y0 < by < y1  # centred on its robot
    assert "FAILED" in fig.axes[0].get_title()


def test_more_failures_than_panels_are_counted(sdss_layout):
    failed = tuple(range(0, 70, 10))
    fig = vf.draw_field(sdss_layout, _outcome(sdss_layout, failed=failed))
    assert len(fig.axes) == 1 + MAX_PANELS
    note = fig.axes[-1].get_xlabel()
    assert f"+{len(failed) - MAX_PANELS} more failed" in note


def test_no_failure_no_red_and_no_panel(tmp_path, demo_layout):
    png = tmp_path / "ok.png"
    vf.field_figure(demo_layout, _outcome(demo_layout, failed=()), png)
    assert _pixels(png, vd.FAILED, tol=20) == 0
    assert len(vf.draw_field(demo_layout, _outcome(demo_layout, failed=())).axes) == 1


def test_animation_failed_robots_distinct_with_legend(tmp_path, sdss_layout):
    out = _outcome(sdss_layout, failed=(40,))
    scene = anim._Scene(sdss_layout, out, "", 4.0, 60)
    labels = [t.get_text() for t in scene.ax.get_legend().get_texts()]
    assert "FAILED robot" in labels and "fiducial / GFA" in labels
    png = tmp_path / "frame.png"
    anim.render_frame(sdss_layout, out, -1, png, dpi=60, size_in=6.0)
    assert _pixels(png, vd.FAILED) > 30
    assert _pixels(png, "tab:orange", tol=25) == 0  # no orange anything: nothing to confuse


@pytest.mark.parametrize("paths", [False, True])
def test_report_draws_each_incomplete_field(tmp_path, paths):
    recs = [_record(0), _record(1, n_failed=2, paths=paths), _record(2, n_failed=1)]
    rep = make_report(_batch(tmp_path / "b.h5", recs), tmp_path / "out")
    assert {"field_1.png", "field_2.png"} <= set(rep["figures"])
    assert [e["figure"] for e in rep["incomplete"]] == ["field_1.png", "field_2.png"]
    png = tmp_path / "out" / "field_1.png"
    assert _pixels(png, vd.FAILED) > 100
    assert "field_1.png" in (tmp_path / "out" / "report.md").read_text()
