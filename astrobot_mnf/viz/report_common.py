"""What every report section shares: statistics, number formats, HTML pieces, the writer.

The field section (:mod:`.report`, :mod:`.report_md`, :mod:`.report_html`) and the
assignment section (:mod:`.report_assignment`) both import this module and nothing of
each other.
"""

from __future__ import annotations

import base64
import json
import re
from html import escape
from pathlib import Path

import numpy as np

from astrobot_mnf.atomic import save_figure_atomic, write_text_atomic

_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1150px;
       color: #222; line-height: 1.35; }
h1 { font-size: 1.4em; margin-bottom: .2em; } h2 { font-size: 1.15em; margin-top: 1.4em; }
table.fields td:nth-child(3) { color: #a00; white-space: nowrap; }
table.fields td:nth-child(5) { min-width: 24em; }
table { border-collapse: collapse; margin: .4em 0; font-size: .9em; }
td, th { border: 1px solid #ccc; padding: 2px 8px; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
code { font-family: ui-monospace, monospace; font-size: .85em; background: #f6f6f6; }
img { max-width: 100%; display: block; margin: .5em 0; }
.note { color: #555; font-size: .9em; }
"""


# an underscore inside a word (max_steps) never starts emphasis in CommonMark: left as is
_MD_SPECIAL = re.compile(r"([\\`*\[\]|~]|(?<!\w)_|_(?!\w))")


def md_text(value) -> str:
    """``value`` as literal Markdown text, safe in a table cell or a heading.

    ``&``, ``<`` and ``>`` become entities (no raw HTML such as ``<img onerror=...>``
    reaches the page), the Markdown punctuation that could change the rendering
    (``|`` that would split a table cell, backticks, ``*``, ``_`` at a word's edge,
    ``~``, brackets and the backslash) is backslash-escaped and line breaks become
    spaces.
    """
    text = " ".join(str(value).splitlines())
    return _MD_SPECIAL.sub(r"\\\1", escape(text, quote=False))


def md_code(value) -> str:
    """``value`` as one Markdown code span, safe in a table cell.

    The fence is one backtick longer than the longest run of backticks in the text,
    ``|`` is escaped (GitHub tables split cells at it even inside code) and line
    breaks become spaces; code spans show ``<`` and ``&`` literally.
    """
    text = " ".join(str(value).splitlines()).replace("|", "\\|")
    fence = "`" * (max((len(m) for m in re.findall("`+", text)), default=0) + 1)
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    return f"{fence}{pad}{text}{pad}{fence}"


def stats(x) -> dict:
    """``n``, mean, std, min, 10 / 50 / 90 % percentiles and max of finite ``x``."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"n": 0}
    q = np.percentile(x, [0, 10, 50, 90, 100])
    keys = ("min", "p10", "median", "p90", "max")
    return {
        "n": int(x.size),
        "mean": float(x.mean()),
        "std": float(x.std()),
        **{k: float(v) for k, v in zip(keys, q, strict=True)},
    }


def pct(x) -> str:
    """A completeness fraction as a percentage that never rounds a miss up to 100 %."""
    if x is None or x != x:
        return "n/a"
    p = 100 * x
    return f"{p:.2f} %" if p >= 100 or round(p, 2) < 100 else f"{p:.4f} %"


def header(batch, batch_path) -> dict:
    """The entries every ``report.json`` starts with (file, command, progress, version)."""
    s = batch.summary
    return {
        "batch": str(batch_path),
        "command_line": str(batch.attrs.get("command_line", "")),
        "fields_finished": int(len(s["job"])),
        "fields_total": int(batch.attrs.get("n_jobs", len(s["job"]))),
        "package_version": str(batch.attrs.get("package_version", "")),
    }


def write(report: dict, out: Path, markdown, html) -> dict:
    """Write ``report.json``, ``report.md`` and ``report.html`` into ``out``; return ``report``.

    ``markdown(report)`` gives the Markdown page, ``html(report, out)`` the HTML one.
    Each is written atomically (a new temporary file and a rename): a symbolic link
    of that name in ``out`` is replaced, never written through.
    """
    write_text_atomic(out / "report.json", json.dumps(report, indent=2, default=_jsonable) + "\n")
    write_text_atomic(out / "report.md", markdown(report))
    write_text_atomic(out / "report.html", html(report, out))
    return report


_UNSAFE_NAME = re.compile(r"[^A-Za-z0-9._-]+")


def name_part(value, limit: int = 80) -> str:
    """``value`` (a name read from a batch file) made safe inside one file name.

    Every run of characters other than letters, digits, ``.``, ``_`` and ``-``
    becomes ``_`` (so no ``/`` and no NUL), leading dots are dropped (no ``..``, no
    hidden file) and the result is cut to ``limit`` characters; never empty.
    """
    part = _UNSAFE_NAME.sub("_", str(value)).lstrip(".")[:limit]
    return part or "_"


def unique_name(name: str, taken: set) -> str:
    """``name``, or ``stem_2.ext``, ``stem_3.ext``, ... when it is in ``taken``; added to it."""
    stem, dot, ext = name.rpartition(".") if "." in name else (name, "", "")
    candidate, k = name, 1
    while candidate in taken:
        k += 1
        candidate = f"{stem}_{k}{dot}{ext}"
    taken.add(candidate)
    return candidate


def save_png(fig, out: Path, name: str) -> Path:
    """Write ``fig`` as the PNG ``out / name`` atomically; the path.

    ``name`` must be a plain file name (:func:`name_part`); a path that would leave
    ``out`` is refused with ``ValueError``. Like ``report_figures.save``, the figure
    is laid out and drawn at 100 dpi.
    """
    path = out / name
    if Path(name).name != name or name in ("", ".", ".."):
        raise ValueError(f"not a plain file name: {name!r}")
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=100, format="png")
    return path


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(type(x))


def html_table(header, rows) -> str:
    """An HTML table of text cells (escaped)."""
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def html_img(path: Path) -> str:
    """A PNG file as an inline ``<img>`` (base64)."""
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{escape(path.stem)}" src="data:image/png;base64,{data}">'


def html_page(title: str, body: list) -> str:
    """A whole self-contained page of the non-empty ``body`` pieces."""
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        f"<title>{escape(title)}</title><style>{_CSS}</style></head>"
        "<body>\n" + "\n".join(b for b in body if b) + "\n</body></html>\n"
    )
