"""A small self-contained HTML animation player (no matplotlib template, no fonts).

The frames are base64 PNG ``data:`` URLs in one JavaScript array; the buttons are
drawn as inline SVG with a plain-ASCII text fallback and a ``title``, so no glyph can
be missing from a font (matplotlib's player used U+23EE/U+23F8/U+23ED, absent from
DejaVu and Liberation) and the page fetches nothing.
"""

from __future__ import annotations

import base64
import json

#: ``(action, ASCII label, tooltip, SVG path in a 16x16 box)`` of every button.
BUTTONS = (
    ("slower", "-", "slower", "M3 7h10v2H3z"),
    ("first", "|<<", "first frame", "M2 2h2v12H2zM14 2v12L5 8z"),
    ("back", "<|", "step back", "M12 2h2v12h-2zM11 2v12L2 8z"),
    ("reverse", "<", "play backwards", "M13 2v12L3 8z"),
    ("pause", "||", "pause", "M3 2h4v12H3zM9 2h4v12H9z"),
    ("play", ">", "play", "M3 2v12l10-6z"),
    ("step", "|>", "step forward", "M2 2h2v12H2zM5 2v12l9-6z"),
    ("last", ">>|", "last frame", "M12 2h2v12h-2zM2 2v12l9-6z"),
    ("faster", "+", "faster", "M7 3h2v4h4v2H9v4H7V9H3V7h4z"),
)

_CSS = """
body { font-family: sans-serif; margin: 1em; }
#frame { display: block; max-width: 100%; image-rendering: auto; }
.controls { margin: 0.4em 0; display: flex; flex-wrap: wrap; gap: 4px; align-items: center; }
.controls button { min-width: 2.6em; height: 2.2em; padding: 0 0.4em; cursor: pointer; }
.controls svg { width: 16px; height: 16px; vertical-align: middle; fill: currentColor; }
.controls .txt { font-family: monospace; font-size: 0.8em; margin-left: 2px; }
#slider { width: 100%; max-width: 640px; }
"""

_JS = """
(function () {
  "use strict";
  var frames = FRAMES;
  var img = document.getElementById("frame");
  var slider = document.getElementById("slider");
  var label = document.getElementById("label");
  var fps = FPS, index = 0, dir = 1, timer = null;
  function show(i) {
    index = Math.max(0, Math.min(frames.length - 1, i));
    img.src = frames[index];
    slider.value = String(index);
    label.textContent = "frame " + (index + 1) + "/" + frames.length + ", " +
      fps.toFixed(1) + " fps";
  }
  function stop() { if (timer !== null) { clearInterval(timer); timer = null; } }
  function tick() {
    var next = index + dir;
    if (next < 0 || next >= frames.length) {
      if (!document.getElementById("loop").checked) { stop(); return; }
      next = dir > 0 ? 0 : frames.length - 1;
    }
    show(next);
  }
  function play(d) {
    stop();
    dir = d;
    if ((d > 0 && index === frames.length - 1) || (d < 0 && index === 0)) {
      show(d > 0 ? 0 : frames.length - 1);
    }
    timer = setInterval(tick, 1000 / fps);
  }
  function speed(f) {
    fps = Math.max(0.5, Math.min(120, fps * f));
    if (timer !== null) { play(dir); }
    show(index);
  }
  var actions = {
    slower: function () { speed(1 / 1.5); },
    first: function () { stop(); show(0); },
    back: function () { stop(); show(index - 1); },
    reverse: function () { play(-1); },
    pause: stop,
    play: function () { play(1); },
    step: function () { stop(); show(index + 1); },
    last: function () { stop(); show(frames.length - 1); },
    faster: function () { speed(1.5); }
  };
  var buttons = document.querySelectorAll("button[data-action]");
  for (var k = 0; k < buttons.length; k++) {
    buttons[k].addEventListener("click", actions[buttons[k].getAttribute("data-action")]);
  }
  slider.addEventListener("input", function () { stop(); show(parseInt(slider.value, 10)); });
  document.addEventListener("keydown", function (e) {
    if (e.key === " ") { e.preventDefault(); if (timer === null) { play(dir); } else { stop(); } }
    else if (e.key === "ArrowLeft") { actions.back(); }
    else if (e.key === "ArrowRight") { actions.step(); }
  });
  slider.max = String(frames.length - 1);
  show(0);
  if (AUTOPLAY) { play(1); }
})();
"""


def png_data_url(png: bytes) -> str:
    """A PNG as a ``data:`` URL."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _button(action: str, text: str, tip: str, svg: str) -> str:
    return (
        f'<button type="button" data-action="{action}" title="{tip}" aria-label="{tip}">'
        f'<svg viewBox="0 0 16 16" aria-hidden="true"><path d="{svg}"/></svg>'
        f'<span class="txt">{escape(text)}</span></button>'
    )


def player_html(
    frames: list[str], fps: float, title: str, generator: str, autoplay: bool = True
) -> str:
    """The complete page: ``frames`` (``data:`` URLs, see :func:`png_data_url`) shown at
    ``fps``, with first/step/play/pause/reverse/last/slower/faster buttons, a frame
    slider, a loop switch, and keys (space: play/pause, arrows: step)."""
    # the frames last: their base64 may hold the other placeholders' letters
    js = (
        _JS.replace("FPS", json.dumps(float(fps)))
        .replace("AUTOPLAY", "true" if autoplay else "false")
        .replace("FRAMES", json.dumps(list(frames)))
    )
    buttons = "\n".join(_button(*b) for b in BUTTONS)
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>\n"
        f"<meta name='generator' content='{escape(generator)}'>\n"
        f"<title>{escape(title or 'astrobot-mnf')}</title>\n<style>{_CSS}</style>\n"
        "</head>\n<body>\n"
        f"<h3>{escape(title)}</h3>\n"
        "<img id='frame' alt='animation frame'>\n"  # the script shows frame 1
        f"<div><input id='slider' type='range' min='0' max='{max(len(frames) - 1, 0)}' "
        "value='0' step='1' aria-label='frame'></div>\n"
        f"<div class='controls'>\n{buttons}\n"
        "<label><input id='loop' type='checkbox'> loop</label>\n"
        "<span id='label'></span></div>\n"
        f"<script>{js}</script>\n</body></html>\n"
    )


def escape(text: str) -> str:
    """``text`` safe inside HTML text and quoted attributes."""
    return (
        str(text)
        .replace("&", "&amp;")
        .replace("<", "&lt;")
        .replace(">", "&gt;")
        .replace("'", "&#39;")
        .replace('"', "&quot;")
    )
