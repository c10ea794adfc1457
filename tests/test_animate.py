"""Animations of planned fields: GIF, self-contained HTML, MP4 only with ffmpeg."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from astrobot_mnf.errors import InputError
from astrobot_mnf.viz import animate as anim


def _outcome(layout, steps=12, failed=(2,)):
    """A fake plan: every robot turns alpha by 90 deg from its fold; ``failed`` miss."""
    arr = layout.arrays
    t = np.linspace(0.0, 1.0, steps + 1)[:, None]
    paths = np.repeat(arr.fold[None], steps + 1, axis=0)
    paths[:, :, 0] = arr.fold[:, 0] + t * (np.pi / 2)
    paths[:, :, 1] = arr.fold[:, 1] - t * 1.5
    reached = np.ones(layout.n_robots, bool)
    reached[list(failed)] = False
    has = np.ones(layout.n_robots, bool)
    has[0] = False
    return SimpleNamespace(
        paths=paths, reached=reached, has_target=has, target_angles=paths[-1], dt=0.05
    )


def test_frame_steps_keep_first_and_last():
    assert anim.frame_steps(10, 100).tolist() == list(range(11))
    f = anim.frame_steps(1000, 50)
    assert f[0] == 0 and f[-1] == 1000 and len(f) == 50 and np.all(np.diff(f) > 0)
    assert anim.frame_steps(0, 5).tolist() == [0]


def test_gif(tmp_path, demo_layout):
    info = anim.animate(demo_layout, _outcome(demo_layout), tmp_path / "f.gif", max_frames=6)
    assert info["frames"] == 6 and info["bytes"] > 0
    with Image.open(tmp_path / "f.gif") as im:
        assert im.n_frames == 6
        first = np.asarray(im.convert("RGB")).copy()
        im.seek(5)
        last = np.asarray(im.convert("RGB"))
    assert np.abs(first.astype(int) - last).sum() > 0  # the robots moved


def test_html_is_self_contained(tmp_path, demo_layout):
    out = tmp_path / "f.html"
    info = anim.animate(demo_layout, _outcome(demo_layout), out, max_frames=4, dpi=40)
    text = out.read_text()
    assert text.startswith("<!DOCTYPE html>") and info["frames"] == 4
    assert text.count("data:image/png;base64") == 4
    assert "http://" not in text and "https://" not in text  # nothing fetched
    assert "1 missed" in text  # the title names the failed robot


def test_failed_robots_are_red(demo_layout):
    scene = anim._Scene(demo_layout, _outcome(demo_layout, failed=(2, 5)), "", 4.0, 40)
    by_color = {line.get_color(): idx.tolist() for idx, line in scene.groups}
    assert by_color["tab:red"] == [2, 5]
    assert by_color["0.6"] == [0]  # robot 0 has no target


def test_render_frame(tmp_path, demo_layout):
    anim.render_frame(demo_layout, _outcome(demo_layout), -1, tmp_path / "f.png", dpi=40)
    with Image.open(tmp_path / "f.png") as im:
        assert im.size == (320, 320)


def test_mp4_needs_ffmpeg(tmp_path, demo_layout, monkeypatch):
    monkeypatch.setattr(anim.shutil, "which", lambda name: None)
    with pytest.raises(InputError, match="needs ffmpeg"):
        anim.animate(demo_layout, _outcome(demo_layout), tmp_path / "f.mp4")


@pytest.mark.parametrize(
    "name, kwargs, match",
    [
        ("f.avi", {}, "unknown format"),
        ("f.gif", {"fps": 0}, "fps"),
        ("f.gif", {"max_frames": 1}, "max_frames"),
        ("nodir/f.gif", {}, "no such directory"),
    ],
)
def test_bad_arguments(tmp_path, demo_layout, name, kwargs, match):
    with pytest.raises(InputError, match=match):
        anim.animate(demo_layout, _outcome(demo_layout), tmp_path / name, **kwargs)


def test_paths_must_fit_the_layout(tmp_path, demo_layout, sdss_layout):
    with pytest.raises(InputError, match="expected"):
        anim.animate(sdss_layout, _outcome(demo_layout), tmp_path / "f.gif")
