"""The report section of a transition batch (``batch --transitions``).

The field report of the direct plans (:mod:`astrobot_mnf.viz.report`), plus a
``transitions`` entry and Markdown section: direct vs A -> fold -> B motion time,
completeness and failures per field pair, and the figure ``transitions.png`` (per
pair, the direct plan's motion time against the via-fold plan's and the lower bound).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from astrobot_mnf.viz import report as field_report
from astrobot_mnf.viz import report_common as rc
from astrobot_mnf.viz.report_common import stats
from astrobot_mnf.viz.report_html import html_report
from astrobot_mnf.viz.report_md import markdown_report


def transition_facts(summary) -> dict:
    """Direct vs via-fold statistics of a transition batch's summary table."""
    s = summary
    complete = s["completeness"] >= 1.0
    return {
        "pairs": int(len(s["completeness"])),
        "direct_complete": int(complete.sum()),
        "via_complete": int((s["via_completeness"] >= 1.0).sum()),
        "via_start_complete": int((s["via_start_completeness"] >= 1.0).sum()),
        "direct_collisions": int(s["collisions"].sum()),
        "via_collisions": int(s["via_collisions"].sum()),
        "direct_motion_time_s": stats(s["motion_time_s"]),
        "via_motion_time_s": stats(s["via_motion_time_s"]),
        "lower_bound_s": stats(s["lower_bound_s"]),
        "time_ratio": stats(s["time_ratio"]),
        "rounds": {
            str(k): int(v)
            for k, v in zip(*np.unique(s["direct_round"], return_counts=True), strict=True)
        },
    }


def _markdown(r: dict) -> str:
    t = r["transitions"]

    def med(key):
        return f"{t[key]['median']:.2f}" if t[key].get("n") else "n/a"

    rounds = ", ".join(f"{k} {v}" for k, v in t["rounds"].items())
    lines = [
        "",
        "## Transitions: direct vs A -> fold -> B",
        "",
        "| | direct | via fold |",
        "|---|---|---|",
        f"| pairs complete | {t['direct_complete']}/{t['pairs']} "
        f"| {t['via_complete']}/{t['pairs']} |",
        f"| pairs starting every robot on A | {t['pairs']}/{t['pairs']} "
        f"| {t['via_start_complete']}/{t['pairs']} |",
        f"| collisions | {t['direct_collisions']} | {t['via_collisions']} |",
        f"| median motion time (s) | {med('direct_motion_time_s')} | {med('via_motion_time_s')} |",
        "",
        f"Median direct / via-fold time ratio {med('time_ratio')}; median lower bound "
        f"{med('lower_bound_s')} s; rounds kept: {rounds}.",
        "",
    ]
    return markdown_report(r) + "\n".join(lines)


#: The ratio direct / via fold the issue asks for, drawn as a guide line.
TARGET_RATIO = 0.6


def transition_figure(summary) -> Figure:
    """Per pair: direct vs via-fold motion time (left, with the lines ``y = x`` and
    ``y = 0.6 x``), and direct, via-fold and lower-bound times by pair (right).

    Incomplete direct plans are drawn in red: their time is not comparable.
    """
    s = summary
    direct = np.asarray(s["motion_time_s"], dtype=float)
    via = np.asarray(s["via_motion_time_s"], dtype=float)
    bound = np.asarray(s["lower_bound_s"], dtype=float)
    complete = np.asarray(s["completeness"], dtype=float) >= 1.0
    fig = Figure(figsize=(11, 4))
    a1, a2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.6]})
    top = float(np.nanmax(np.concatenate([direct, via, [1.0]]))) * 1.08
    line = np.array([0.0, top])
    a1.plot(line, line, color="0.6", lw=1, label="direct = via fold")
    a1.plot(line, TARGET_RATIO * line, color="0.6", lw=1, ls="--", label="direct = 0.6 via fold")
    a1.scatter(via[complete], direct[complete], s=18, color="tab:blue", label="complete")
    a1.scatter(via[~complete], direct[~complete], s=18, color="tab:red", label="incomplete")
    a1.set_xlim(0, top)
    a1.set_ylim(0, top)
    a1.set_xlabel("A -> fold -> B motion time (s)")
    a1.set_ylabel("direct motion time (s)")
    a1.legend(fontsize=8, loc="upper left")
    order = np.argsort(via, kind="stable")
    x = np.arange(len(order))
    a2.plot(x, via[order], "o", ms=4, color="0.5", label="via fold")
    a2.plot(x, direct[order], "o", ms=4, color="tab:blue", label="direct")
    a2.plot(x, bound[order], "_", ms=10, color="k", label="lower bound")
    bad = ~complete[order]
    a2.plot(x[bad], direct[order][bad], "o", ms=4, color="tab:red", label="direct, incomplete")
    a2.set_ylim(0, top)
    a2.set_xlabel("field pair (by via-fold time)")
    a2.set_ylabel("motion time (s)")
    a2.legend(fontsize=8, loc="lower right")
    return fig


def draw(batch, batch_path, out: Path) -> dict:
    """The field report of the direct plans plus the ``transitions`` section and figure."""
    report = field_report.draw(batch, batch_path, out)
    report["transitions"] = transition_facts(batch.summary)
    rc.save_png(transition_figure(batch.summary), out, "transitions.png")
    report["figures"] = [*report["figures"], "transitions.png"]
    return rc.write(report, out, _markdown, html_report)


def headline(report: dict, outdir) -> str:
    """The line ``astrobot-mnf report`` prints about a transition batch's report."""
    t = report["transitions"]
    ratio = t["time_ratio"].get("median")
    shown = f"{ratio:.2f}" if ratio is not None else "n/a"
    return (
        f"{field_report.headline(report, outdir)}; direct complete in "
        f"{t['direct_complete']}/{t['pairs']} pairs, median time ratio {shown}"
    )
