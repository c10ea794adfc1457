"""The batch report as one self-contained HTML page (figures inlined as base64 PNG)."""

from __future__ import annotations

import base64
from html import escape
from pathlib import Path

from astrobot_mnf.viz.report_md import (
    INCOMPLETE_HEADER,
    INCOMPLETE_INTRO,
    field_cells,
    pct,
    summary_rows,
    timing_note,
)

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


def _table(header, rows) -> str:
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def _img(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return f'<img alt="{escape(path.stem)}" src="data:image/png;base64,{data}">'


def _incomplete(r: dict) -> str:
    if not r["incomplete"]:
        return "<p>None: every finished field reached all its targets.</p>"
    rows = "".join(
        "<tr>"
        + "".join(f"<td>{escape(c).replace('; ', '<br>')}</td>" for c in field_cells(e))
        + f"<td><code>{escape(e['command'])}</code></td></tr>"
        for e in r["incomplete"]
    )
    head = "".join(f"<th>{escape(h)}</th>" for h in INCOMPLETE_HEADER)
    intro = f"<p>{len(r['incomplete'])} {escape(INCOMPLETE_INTRO)}</p>"
    return f"{intro}<table class='fields'><tr>{head}</tr>{rows}</table>"


def _sweeps(r: dict) -> str:
    parts = []
    for name, rows in r["sweeps"].items():
        parts.append(f"<h2>Completeness versus {escape(name)}</h2>")
        parts.append(
            _table(
                (name, "fields", "incomplete", "mean", "median", "10 %", "90 %"),
                [
                    (
                        "none" if row["value"] is None else row["value"],
                        row["n"],
                        row["incomplete"],
                        *(pct(row.get(k)) for k in ("mean", "median", "p10", "p90")),
                    )
                    for row in rows
                ],
            )
        )
    return "\n".join(parts)


def html_report(r: dict, outdir) -> str:
    """The whole report as one HTML page; the figures are read from ``outdir``.

    Parameters
    ----------
    r : dict
        The report dictionary of :func:`~astrobot_mnf.viz.report.make_report`.
    outdir : str or Path
        Where the figures were written.

    Returns
    -------
    str
        A page that needs no other file (no scripts, no external resources).
    """
    out = Path(outdir)
    figs = {f: _img(out / f) for f in r["figures"]}
    made = f"<p class='note'>Made by <code>{escape(r['command_line'])}</code></p>"
    failures = (
        _table(("reason", "robots"), list(r["failures"].items()))
        if r["failures"]
        else "<p>None.</p>"
    )
    body = [
        f"<h1>Batch report: {escape(r['batch'])}</h1>",
        f"<p>{r['fields_finished']} of {r['fields_total']} fields finished "
        f"(astrobot-mnf {escape(r['package_version'])}); layout "
        f"<code>{escape(r['layout'])}</code>.</p>",
        made if r["command_line"] else "",
        _table(("quantity", "value"), summary_rows(r)),
        f"<p class='note'>{escape(timing_note(r))}</p>",
        figs.get("completeness.png", ""),
        "<h2>Incomplete fields</h2>",
        _incomplete(r),
        "<h2>Convergence</h2>",
        figs.get("convergence.png", ""),
        figs.get("progress.png", ""),
        _sweeps(r),
        *[v for k, v in figs.items() if k.startswith("completeness_vs_")],
        "<h2>Failure reasons</h2>",
        failures,
        figs.get("failures.png", ""),
    ]
    return _page(f"Batch report: {r['batch']}", body)


def _page(title: str, body: list) -> str:
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        f"<title>{escape(title)}</title><style>{_CSS}</style></head>"
        "<body>\n" + "\n".join(b for b in body if b) + "\n</body></html>\n"
    )


def assignment_html(r: dict, outdir) -> str:
    """The report of an assignment batch as one self-contained HTML page.

    Parameters
    ----------
    r : dict
        The report dictionary of an assignment batch (``make_report``).
    outdir : str or Path
        Where the figures were written.
    """
    from astrobot_mnf.viz.report_assignment import (
        GROUP_HEADER,
        group_cells,
        idle_rows,
        paired_text,
    )
    from astrobot_mnf.viz.report_md import assignment_intro

    out = Path(outdir)
    title = f"Assignment batch report: {r['batch']}"
    made = f"<p class='note'>Made by <code>{escape(r['command_line'])}</code></p>"
    body = [
        f"<h1>{escape(title)}</h1>",
        f"<p>{escape(assignment_intro(r))}</p>",
        made if r["command_line"] else "",
        _table(GROUP_HEADER, [group_cells(g) for g in r["groups"]]),
        f"<p>{escape(paired_text(r))} Collisions in the planned assignments: "
        f"{r['collisions']}; idle robots without an explanation: {r['unexplained_idle']}.</p>",
        *[_img(out / f) for f in r["figures"]],
        "<h2>Idle robots and why</h2>",
        _table(("targets / robot", "method", "idle robots (summed)"), idle_rows(r)),
    ]
    return _page(title, body)
