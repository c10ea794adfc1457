"""The report section of a transition batch (``batch --transitions``).

The field report of the direct plans (:mod:`astrobot_mnf.viz.report`), plus a
``transitions`` entry and Markdown section: direct vs A -> fold -> B motion time,
completeness and failures per field pair.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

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
        f"| collisions | {t['direct_collisions']} | {t['via_collisions']} |",
        f"| median motion time (s) | {med('direct_motion_time_s')} | {med('via_motion_time_s')} |",
        "",
        f"Median direct / via-fold time ratio {med('time_ratio')}; median lower bound "
        f"{med('lower_bound_s')} s; rounds kept: {rounds}.",
        "",
    ]
    return markdown_report(r) + "\n".join(lines)


def draw(batch, batch_path, out: Path) -> dict:
    """The field report of the direct plans plus the ``transitions`` section."""
    report = field_report.draw(batch, batch_path, out)
    report["transitions"] = transition_facts(batch.summary)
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
