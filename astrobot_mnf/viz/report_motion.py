"""The report section of a trajectory batch (``batch --trajectories``).

The field report (:mod:`astrobot_mnf.viz.report`), plus a ``motion`` entry, a Markdown
and HTML section and the figure ``motion.png``: per field, the exported (executed)
motion time against its lower bound, their ratio (and the raw plan's), the export's
wall time against the planning's, the points per joint and how many exported motions
were verified.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from astrobot_mnf.viz import report as field_report
from astrobot_mnf.viz import report_common as rc
from astrobot_mnf.viz import report_figures as rf
from astrobot_mnf.viz.report_common import html_table, stats
from astrobot_mnf.viz.report_html import html_report
from astrobot_mnf.viz.report_md import fmt_stats, markdown_report

FIGURE = "motion.png"


def motion_facts(summary) -> dict:
    """Exported-motion statistics of a trajectory batch's summary table."""
    s = summary
    ratio = np.asarray(s["executed_ratio"], dtype=float)
    finite = np.isfinite(ratio)
    worst = int(np.argmax(np.where(finite, ratio, -np.inf))) if finite.any() else None
    return {
        "fields": int(len(ratio)),
        "verified": int(np.asarray(s["export_verified"], dtype=bool).sum()),
        "executed_motion_s": stats(s["executed_motion_s"]),
        "lower_bound_s": stats(s["lower_bound_s"]),
        "executed_ratio": stats(ratio),
        "raw_ratio": stats(s["raw_ratio"]),
        "fields_ratio_at_most_1_03": int((ratio[finite] <= 1.03).sum()),
        "fields_ratio_at_most_1_05": int((ratio[finite] <= 1.05).sum()),
        "worst": None
        if worst is None
        else {"job": int(s["job"][worst]), "seed": int(s["seed"][worst]), "ratio": ratio[worst]},
        "export_wall_s": stats(s["export_wall_s"]),
        "plan_wall_s": stats(s["wall_s"]),
        "points_per_joint": stats(s["points_per_joint"]),
        "points_per_joint_max": int(np.max(s["points_per_joint_max"], initial=0)),
        "min_clearance_mm": stats(s["export_min_clearance"]),
    }


def motion_rows(m: dict) -> list[tuple[str, str]]:
    """``(quantity, value)`` rows of the motion table (Markdown and HTML)."""
    worst = m["worst"]
    where = f" (job {worst['job']}, seed {worst['seed']})" if worst else ""
    return [
        ("exported motions verified", f"{m['verified']} of {m['fields']}"),
        ("exported motion time", fmt_stats(m["executed_motion_s"], unit=" s")),
        ("lower bound", fmt_stats(m["lower_bound_s"], unit=" s")),
        ("exported / lower bound", fmt_stats(m["executed_ratio"], digits=3)),
        ("raw plan / lower bound", fmt_stats(m["raw_ratio"], digits=3)),
        (
            "fields at or below 1.03 / 1.05",
            f"{m['fields_ratio_at_most_1_03']} / {m['fields_ratio_at_most_1_05']}",
        ),
        (
            "worst exported / lower bound",
            f"{m['executed_ratio'].get('max', float('nan')):.3f}{where}",
        ),
        ("export wall time per field", fmt_stats(m["export_wall_s"], unit=" s")),
        ("planning wall time per field", fmt_stats(m["plan_wall_s"], unit=" s")),
        ("points per joint (field medians)", fmt_stats(m["points_per_joint"], digits=1)),
        ("most points on one joint", str(m["points_per_joint_max"])),
        ("smallest clearance of an exported motion", fmt_stats(m["min_clearance_mm"], digits=4)),
    ]


def _markdown(r: dict) -> str:
    lines = ["", "## Exported motion (hardware trajectories)", ""]
    lines += ["| quantity | value |", "|---|---|"]
    lines += [f"| {q} | {v} |" for q, v in motion_rows(r["motion"])]
    lines += ["", f"The figure `{FIGURE}` (above) draws both per field.", ""]
    return markdown_report(r) + "\n".join(lines)


def _html(r: dict, outdir) -> str:
    section = (
        "<h2>Exported motion (hardware trajectories)</h2>"
        + html_table(("quantity", "value"), motion_rows(r["motion"]))
        + rc.html_img(Path(outdir) / FIGURE)
        + "<p class='note'>Lower bound: every joint its travel at its own robot's speed "
        "limit; the raw plan is the planner's dense path, the exported motion what the "
        "hardware executes.</p>"
    )
    page = html_report(r, outdir)
    return page.replace("\n</body>", "\n" + section + "\n</body>", 1)


def draw(batch, batch_path, out: Path) -> dict:
    """The field report plus the ``motion`` section and ``motion.png``."""
    report = field_report.draw(batch, batch_path, out)
    report["motion"] = motion_facts(batch.summary)
    rc.save_png(rf.motion_figure(batch.summary), out, FIGURE)
    report["figures"].append(FIGURE)
    return rc.write(report, out, _markdown, _html)


def headline(report: dict, outdir) -> str:
    """The line ``astrobot-mnf report`` prints about a trajectory batch's report."""
    m = report["motion"]
    ratio = m["executed_ratio"].get("median")
    shown = f"{ratio:.3f}" if ratio is not None else "n/a"
    return (
        f"{field_report.headline(report, outdir)}; {m['verified']}/{m['fields']} exported "
        f"motions verified, median motion / lower bound {shown}"
    )
