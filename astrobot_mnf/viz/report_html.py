"""The field batch report as one self-contained HTML page (figures inlined as base64 PNG)."""

from __future__ import annotations

from html import escape
from pathlib import Path

from astrobot_mnf.viz.report_common import html_img, html_page, html_table, pct
from astrobot_mnf.viz.report_md import (
    INCOMPLETE_HEADER,
    INCOMPLETE_INTRO,
    field_cells,
    summary_rows,
    timing_note,
)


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
            html_table(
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
    figs = {f: html_img(out / f) for f in r["figures"]}
    made = f"<p class='note'>Made by <code>{escape(r['command_line'])}</code></p>"
    failures = (
        html_table(("reason", "robots"), list(r["failures"].items()))
        if r["failures"]
        else "<p>None.</p>"
    )
    body = [
        f"<h1>Batch report: {escape(r['batch'])}</h1>",
        f"<p>{r['fields_finished']} of {r['fields_total']} fields finished "
        f"(astrobot-mnf {escape(r['package_version'])}); layout "
        f"<code>{escape(r['layout'])}</code>.</p>",
        made if r["command_line"] else "",
        html_table(("quantity", "value"), summary_rows(r)),
        f"<p class='note'>{escape(timing_note(r))}</p>",
        figs.get("completeness.png", ""),
        "<h2>Incomplete fields</h2>",
        _incomplete(r),
        *[v for k, v in figs.items() if k.startswith("field_")],  # zooms on the failures
        "<h2>Convergence</h2>",
        figs.get("convergence.png", ""),
        figs.get("progress.png", ""),
        _sweeps(r),
        *[v for k, v in figs.items() if k.startswith("completeness_vs_")],
        "<h2>Failure reasons</h2>",
        failures,
        figs.get("failures.png", ""),
    ]
    if r.get("local_planner"):
        body += ["<h2>Local planner</h2>", html_table(("robots", "count"), r["local_planner"])]
    return html_page(f"Batch report: {r['batch']}", body)
