"""Animate a planned field: GIF, self-contained HTML, or MP4 (with ffmpeg).

Robots (beta-arm capsules drawn at their true width, alpha arms thin), fibers,
targets and obstacles move through the plan; robots that miss their target are
red, robots without a target grey; a time stamp counts the motion. Figures are
built with :class:`matplotlib.figure.Figure` on an Agg canvas, never through
pyplot, so the caller's matplotlib state is untouched.

Long plans are sampled: at most ``max_frames`` frames, evenly spaced over the
steps, always including the first and the last.
"""

from __future__ import annotations

import shutil
import time
from io import BytesIO
from pathlib import Path

import numpy as np
from matplotlib import rc_context
from matplotlib.animation import FFMpegWriter, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from astrobot_mnf import kinematics as kin
from astrobot_mnf.atomic import (
    atomic_path,
    save_figure_atomic,
    write_bytes_atomic,
    write_text_atomic,
)
from astrobot_mnf.errors import InputError
from astrobot_mnf.viz.draw import FAILED, OBSTACLE, TARGET, draw_obstacles
from astrobot_mnf.viz.player import player_html, png_data_url

#: Written into every GIF (comment) and HTML page (generator) this module makes, so that
#: ``--animate`` replaces its own earlier output without ``--force`` and nothing else.
ANIMATION_MARK = b"astrobot-mnf animation"

FORMATS = (".gif", ".html", ".mp4")
_REACHED, _FAILED, _IDLE = "tab:blue", FAILED, "0.6"
_COLORS = 96  # palette size of GIF and HTML frames


def frame_steps(steps: int, max_frames: int) -> np.ndarray:
    """Step indices of the frames: ``min(steps + 1, max_frames)`` of them, first and last kept."""
    n = min(steps + 1, max_frames)
    return np.unique(np.round(np.linspace(0, steps, n)).astype(int))


def _rgb_frame(fig, dpi) -> Image.Image:
    buf = BytesIO()
    fig.savefig(buf, format="rgba", dpi=dpi)
    w, h = fig.canvas.get_width_height(physical=True)
    return Image.frombuffer("RGBA", (w, h), buf.getbuffer(), "raw", "RGBA", 0, 1).convert("RGB")


def _palette(images: list) -> Image.Image:
    """One palette for every frame, from a strip of the given frames (the colours are few)."""
    strip = Image.new("RGB", (images[0].width, images[0].height * len(images)))
    for k, im in enumerate(images):
        strip.paste(im, (0, k * im.height))
    return strip.quantize(colors=_COLORS, method=Image.Quantize.MEDIANCUT)


class _GifWriter(PillowWriter):
    """matplotlib's PillowWriter, with one shared palette instead of one per frame.

    Pillow quantizes each RGB frame on its own when it writes a GIF (about 0.2 s a
    frame at 640 px); mapping every frame to one palette of the few colours the
    figure uses is some 20 times faster and the file smaller.
    """

    def finish(self):
        frames = self._frames
        pal = _palette([frames[0], frames[len(frames) // 2], frames[-1]])
        quant = [f.quantize(palette=pal, dither=Image.Dither.NONE) for f in frames]
        buf = BytesIO()  # whole in memory first: a full disk never leaves half a GIF
        quant[0].save(
            buf,
            format="GIF",
            save_all=True,
            append_images=quant[1:],
            duration=int(1000 / self.fps),
            loop=0,
            comment=ANIMATION_MARK,  # lets a later run recognise its own file
        )
        write_bytes_atomic(self.outfile, buf.getvalue())


class _HtmlWriter:
    """Frames as palette PNGs (some 4 times smaller than full-colour ones) into our own
    player page (:mod:`.player`): no matplotlib template, no icon font."""

    def __init__(self, fps: float):
        self.fps, self.frames, self._pal = fps, [], None

    def grab(self, fig, dpi: int) -> None:
        im = _rgb_frame(fig, dpi)
        if self._pal is None:
            self._pal = _palette([im])
        png = BytesIO()
        im.quantize(palette=self._pal, dither=Image.Dither.NONE).save(png, format="png")
        self.frames.append(png_data_url(png.getvalue()))

    def write(self, path: Path, title: str) -> None:
        page = player_html(self.frames, self.fps, title, ANIMATION_MARK.decode())
        write_text_atomic(path, page)


def _check(layout, outcome, path, fps, max_frames) -> tuple[Path, str]:
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".htm":
        suffix = ".html"
    if suffix not in FORMATS:
        raise InputError(
            f"--animate: {path.name!r}: unknown format (use a .gif, .html or .mp4 file name)"
        )
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not 0 < fps <= 120:
        raise InputError(f"fps: must be a number in (0, 120], got {fps!r}")
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 2:
        raise InputError(f"max_frames: must be an integer >= 2, got {max_frames!r}")
    paths = np.asarray(outcome.paths)
    if paths.ndim != 3 or paths.shape[1:] != (layout.n_robots, 2):
        raise InputError(
            f"animate: outcome.paths has shape {paths.shape}, expected (T+1, "
            f"{layout.n_robots}, 2) for this layout"
        )
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise InputError("--animate: an .mp4 needs ffmpeg on PATH (not found); use .gif or .html")
    if not path.parent.is_dir():
        raise InputError(f"--animate: no such directory: {str(path.parent)!r}")
    return path, suffix


class _Scene:
    """The figure and the artists one frame updates."""

    def __init__(self, layout, outcome, title: str, size_in: float, dpi: int):
        self.layout, self.outcome = layout, outcome
        self.arr = arr = layout.arrays
        self.paths = np.asarray(outcome.paths, float)
        self.dt = _step_seconds(outcome)
        fig = Figure(figsize=(size_in, size_in), dpi=dpi)
        FigureCanvasAgg(fig)
        ax = fig.add_axes((0.02, 0.02, 0.96, 0.92))
        ax.set_aspect("equal")
        ax.set_axis_off()
        _, rmax = kin.patrol_radii(arr)
        xy = np.vstack([arr.base, layout.obstacle_capsules.seg.reshape(-1, 2)])
        pad = float(rmax.max()) + 3.0
        lo, hi = xy.min(0) - pad, xy.max(0) + pad
        half = float((hi - lo).max()) / 2
        mid = (hi + lo) / 2
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        pts_per_mm = 0.96 * size_in * 72.0 / (2 * half)
        has = np.asarray(outcome.has_target, bool)
        failed = has & ~np.asarray(outcome.reached, bool)
        colors = np.where(failed, _FAILED, np.where(has, _REACHED, _IDLE))
        draw_obstacles(ax, layout)
        tgt = kin.fiber(arr, np.asarray(outcome.target_angles, float))
        ax.plot(*tgt[has & ~failed].T, "x", color=TARGET, ms=3, mew=0.8, ls="none")
        ax.plot(*tgt[failed].T, "o", mfc="none", color=_FAILED, ms=7, mew=1.2, ls="none")
        # a ring of fixed size on screen round each failed robot: visible on 500 robots
        ax.plot(*arr.base[failed].T, "o", mfc="none", mec=_FAILED, ms=16, mew=1.8, ls="none")
        ax.plot(*arr.base.T, ".", color="k", ms=1.0, ls="none")
        # one line per (colour, capsule width), its robots' segments separated by nan:
        # a single path draws far faster than a collection of 500 small ones
        widths = np.round(np.maximum(2 * arr.beta_capsule[:, 2] * pts_per_mm, 0.5), 2)
        self.groups = []
        for color, width in sorted(set(zip(colors.tolist(), widths.tolist(), strict=True))):
            idx = np.flatnonzero((colors == color) & (widths == width))
            bad = color == _FAILED  # opaque and on top: not blended into a neighbour
            kw = dict(color=color, lw=width, alpha=1.0 if bad else 0.75, zorder=4 if bad else 2)
            kw["solid_capstyle"] = "round"
            self.groups.append((idx, ax.plot([], [], **kw)[0]))
        (self.alpha,) = ax.plot([], [], color="0.25", lw=max(0.4, 0.6 * pts_per_mm))
        (self.fiber,) = ax.plot([], [], ".", color="k", ms=1.5, ls="none")
        n_t, n_r = int(has.sum()), int((has & ~failed).sum())
        head = f"{title or layout.name or 'field'}: {n_r}/{n_t} targets reached"
        if failed.any():
            head += f", {int(failed.sum())} missed (red)"
        fig.suptitle(head, fontsize=10, y=0.985)
        _legend(ax, failed.any(), (~has).any())
        self.clock = ax.text(0.01, 0.99, "", transform=ax.transAxes, va="top", fontsize=9)
        self.fig, self.ax = fig, ax

    def draw(self, step: int):
        q = self.paths[step]
        p0, p1 = kin.beta_segment(self.arr, q)
        el = kin.elbow(self.arr, q)
        for idx, line in self.groups:
            line.set_data(*_polyline(p0[idx], p1[idx]))
        self.alpha.set_data(*_polyline(self.arr.base, el))
        self.fiber.set_data(*kin.fiber(self.arr, q).T)
        steps = len(self.paths) - 1
        self.clock.set_text(f"t = {step * self.dt:6.2f} s   step {step}/{steps}")


def _legend(ax, failed: bool, idle: bool) -> None:
    """What the colours mean (the failed entry only when a robot failed)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    items = [(Line2D([], [], color=_REACHED, lw=3), "robot")]
    if failed:
        ring = Line2D([], [], color=_FAILED, lw=3, marker="o", ms=9, mfc="none")
        items.append((ring, "FAILED robot"))
    if idle:
        items.append((Line2D([], [], color=_IDLE, lw=3), "no target"))
    items.append((Line2D([], [], color=TARGET, marker="x", ls="none"), "target"))
    items.append((Patch(color=OBSTACLE), "fiducial / GFA"))
    handles, labels = zip(*items, strict=True)
    ax.legend(handles, labels, loc="lower left", fontsize=7, framealpha=0.85)


def _polyline(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segments ``p0[k] -> p1[k]`` as one x, y polyline broken by nan."""
    pts = np.stack([p0, p1, np.full_like(p0, np.nan)], axis=1).reshape(-1, 2)
    return pts[:, 0], pts[:, 1]


def _step_seconds(outcome) -> float:
    dt = getattr(outcome, "dt", None)
    if dt is None:
        steps = len(outcome.paths) - 1
        dt = float(outcome.motion_time_s) / steps if steps else 0.0
    return float(dt)


def animate(
    layout,
    outcome,
    path,
    fps: float = 15,
    max_frames: int = 150,
    dpi: int = 80,
    size_in: float = 8.0,
    title: str = "",
) -> dict:
    """Write an animation of a planned field.

    Parameters
    ----------
    layout : Layout
        The layout the field was planned on.
    outcome : FieldOutcome
        Uses ``paths`` ``(T+1, N, 2)`` rad, ``reached``, ``has_target``,
        ``target_angles`` and ``dt`` (or ``motion_time_s``).
    path : str or Path
        ``.gif`` (Pillow), ``.html`` (self-contained, matplotlib's jshtml; opens in a
        browser) or ``.mp4`` (needs ffmpeg).
    fps : float
        Frames per second of the animation.
    max_frames : int
        At most this many frames, evenly spaced over the steps.
    dpi, size_in : int, float
        Figure resolution and size (inches, square).
    title : str
        Title; the layout name by default.

    Returns
    -------
    dict
        ``path``, ``frames``, ``seconds`` (wall time) and ``bytes`` written.

    Raises
    ------
    InputError
        Unknown file type, bad ``fps``/``max_frames``, paths that do not fit the
        layout, a missing directory, or ``.mp4`` without ffmpeg.
    """
    path, kind = _check(layout, outcome, path, fps, max_frames)
    t0 = time.perf_counter()
    scene = _Scene(layout, outcome, title, size_in, dpi)
    frames = frame_steps(len(scene.paths) - 1, max_frames)
    try:
        if kind == ".html":
            _write_html(scene, frames, path, fps, dpi)
        elif kind == ".gif":
            _write_frames(_GifWriter(fps=fps), scene, frames, path, dpi)
        else:  # ffmpeg writes a file of its own: into a temporary one, renamed when whole
            with atomic_path(path) as tmp:
                _write_frames(
                    FFMpegWriter(fps=fps, extra_args=["-f", "mp4"]), scene, frames, tmp, dpi
                )
    except OSError as exc:
        raise InputError(f"--animate: cannot write: {exc.strerror or exc}", str(path)) from None
    return {
        "path": str(path),
        "frames": int(len(frames)),
        "seconds": time.perf_counter() - t0,
        "bytes": path.stat().st_size,
    }


def render_frame(layout, outcome, step: int, path, dpi: int = 80, size_in: float = 8.0) -> None:
    """Write one frame (the plan at ``step``; ``-1`` for the last) as a PNG."""
    scene = _Scene(layout, outcome, "", size_in, dpi)
    scene.draw(int(np.arange(len(scene.paths))[step]))
    save_figure_atomic(scene.fig, path, dpi=dpi)


def _write_frames(writer, scene, frames, path, dpi: int) -> None:
    """Draw every frame into a matplotlib movie writer that writes ``path``."""
    with rc_context({"animation.frame_format": "png"}):
        with writer.saving(scene.fig, path, dpi=dpi):
            for step in frames:
                scene.draw(int(step))
                writer.grab_frame()


def _write_html(scene, frames, path: Path, fps: float, dpi: int) -> None:
    """Every frame into one self-contained player page that names the field."""
    writer = _HtmlWriter(fps)
    for step in frames:
        scene.draw(int(step))
        writer.grab(scene.fig, dpi)
    writer.write(path, scene.fig.texts[0].get_text() if scene.fig.texts else "")
