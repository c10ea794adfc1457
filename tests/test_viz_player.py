"""The HTML animation player: our own page, every frame in it, ASCII/SVG buttons, nothing
fetched, valid JavaScript (node), and (slow, with a headless browser) it renders."""

from __future__ import annotations

import re
import shutil
import subprocess
from html.parser import HTMLParser

import pytest

from astrobot_mnf.viz import animate as anim
from astrobot_mnf.viz import player
from tests.test_viz_failures import _outcome

ACTIONS = {"first", "back", "reverse", "pause", "play", "step", "last", "slower", "faster"}


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.buttons, self.scripts, self.urls, self.svg_in_button = [], [], [], 0
        self._button, self._script = None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if key in a:
                self.urls.append(a[key])
        if tag == "button":
            self._button = {"action": a.get("data-action"), "title": a.get("title"), "text": ""}
        elif tag == "svg" and self._button is not None:
            self.svg_in_button += 1
        elif tag == "script":
            self._script = ""

    def handle_endtag(self, tag):
        if tag == "button":
            self.buttons.append(self._button)
            self._button = None
        elif tag == "script":
            self.scripts.append(self._script)
            self._script = None

    def handle_data(self, data):
        if self._button is not None:
            self._button["text"] += data
        if self._script is not None:
            self._script += data


@pytest.fixture(scope="module")
def page(tmp_path_factory, demo_layout):
    out = tmp_path_factory.mktemp("player") / "f.html"
    info = anim.animate(demo_layout, _outcome(demo_layout), out, max_frames=5, dpi=40)
    return out, out.read_text(encoding="utf-8"), info


def test_every_frame_is_in_the_script(page):
    _, text, info = page
    parsed = _Page()
    parsed.feed(text)
    (script,) = parsed.scripts
    frames = re.findall(r'"(data:image/png;base64,[A-Za-z0-9+/=]+)"', script)
    assert len(frames) == info["frames"] == 5 == text.count("data:image/png;base64,")
    assert len(set(frames)) == 5  # five different pictures


def test_buttons_are_ascii_with_inline_svg(page):
    parsed = _Page()
    parsed.feed(page[1])
    assert {b["action"] for b in parsed.buttons} == ACTIONS
    assert parsed.svg_in_button == len(ACTIONS)
    for b in parsed.buttons:
        assert b["text"].strip() and b["text"].isascii() and b["title"], b
    assert page[1].isascii()  # no glyph a font could lack, anywhere on the page


def test_nothing_is_fetched_and_no_matplotlib_template(page):
    _, text, _ = page
    parsed = _Page()
    parsed.feed(text)
    assert parsed.urls == []  # the script sets the frames; no src or href at all
    assert "http://" not in text and "https://" not in text and "<link" not in text
    assert "font-awesome" not in text and "anim_step" not in text  # not HTMLWriter's page
    assert anim.ANIMATION_MARK.decode() in text[:400] and "1 missed" in text


def test_placeholders_do_not_touch_frame_data():
    frames = ["data:image/png;base64,FPSAUTOPLAYFRAMES"]
    text = player.player_html(frames, 7, "t <x>", "gen")
    assert frames[0] in text and "var fps = 7.0" in text and "t &lt;x&gt;" in text


@pytest.mark.skipif(shutil.which("node") is None, reason="node not installed")
def test_script_parses(page, tmp_path):
    parsed = _Page()
    parsed.feed(page[1])
    js = tmp_path / "p.js"
    js.write_text(parsed.scripts[0])
    proc = subprocess.run(["node", "--check", str(js)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def _browser():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@pytest.mark.slow
@pytest.mark.skipif(_browser() is None, reason="no headless Chromium/Chrome")
def test_page_renders_in_a_headless_browser(page, tmp_path):
    shot = tmp_path / "shot.png"
    cmd = [_browser(), "--headless", "--disable-gpu", "--no-sandbox",
           f"--screenshot={shot}", "--window-size=800,900", page[0].as_uri()]  # fmt: skip
    subprocess.run(cmd, capture_output=True, timeout=120)
    from PIL import Image

    with Image.open(shot) as im:
        assert im.size == (800, 900) and len(im.convert("L").getcolors(1 << 20)) > 2
