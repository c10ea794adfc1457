"""The field batch report as Markdown, and the text pieces the HTML page shares with it."""

from __future__ import annotations

from astrobot_mnf.viz.report_common import md_code, md_text, pct


def fmt_stats(st: dict, scale=1.0, unit="", digits=2) -> str:
    """``mean, median, 10-90 %`` of a :func:`~astrobot_mnf.viz.report_common.stats` dict."""
    if not st.get("n"):
        return "n/a"
    f = f"{{:.{digits}f}}"
    m, md = f.format(st["mean"] * scale), f.format(st["median"] * scale)
    lo, hi = f.format(st["p10"] * scale), f.format(st["p90"] * scale)
    return f"mean {m}{unit}, median {md}{unit}, 10-90 % {lo}-{hi}{unit}"


def summary_rows(r: dict) -> list[tuple[str, str]]:
    """``(quantity, value)`` rows of the summary table."""
    n_reached = r["robot_arrival_s"].get("n", 0)
    return [
        ("completeness per field", fmt_stats(r["completeness"], 100, " %")),
        ("fields complete", f"{r['fields_complete']} of {r['fields_finished']}"),
        ("fields incomplete", str(r["fields_incomplete"])),
        ("steps per field", fmt_stats(r["steps"], digits=0)),
        ("motion time per field", fmt_stats(r["motion_time_s"], unit=" s")),
        ("robot starts moving at", fmt_stats(r["robot_start_s"], unit=" s")),
        ("robot moves (start to arrival)", fmt_stats(r["robot_moving_s"], unit=" s")),
        ("robot arrives at", fmt_stats(r["robot_arrival_s"], unit=" s")),
        (
            "robots arriving in their field's last step",
            f"{r['robots_arriving_in_last_step']} of {n_reached} that reach",
        ),
        ("wall time per field", fmt_stats(r["wall_s_per_field"], unit=" s")),
        ("collisions (FCL-verified)", str(r["collisions"])),
    ]


def timing_note(r: dict) -> str:
    """What the per-robot times mean for this batch, in one paragraph."""
    parts = []
    if r.get("direction") == "reverse":
        parts.append(
            "Direction reverse (the default): each field is planned from the targets to "
            "the fold and played back, so a robot arrives on its target when its reversed "
            f"motion began: {r['robots_arriving_in_last_step']} of "
            f"{r['robot_arrival_s'].get('n', 0)} robots that reach arrive in their field's "
            "last step. What differs between robots is when they start moving."
        )
    if r["start_times_from"] == "paths":
        parts.append("Start times are derived from the stored paths.")
    elif not r["start_times_from"]:
        parts.append(
            "This file stores neither per-robot start steps nor paths, so start and "
            "moving times are not shown: rerun the batch with this version (it stores "
            "start_step) or with --keep-paths."
        )
    if not any("travel_done_pct" in p for p in r["completeness_vs_time"]):
        parts.append("The joint-travel curve of the progress figure needs --keep-paths.")
    return " ".join(parts)


def failed_text(entry: dict) -> str:
    """The failed robots of one incomplete field in one line.

    ``robot reason (blocked by a, b, c)``, ``; ``-separated.
    """
    parts = []
    for f in entry["failed"]:
        by = f" (blocked by {', '.join(map(str, f['blocking']))})" if f["blocking"] else ""
        parts.append(f"{f['robot']} {f['reason']}{by}")
    return "; ".join(parts)


def field_cells(e: dict) -> tuple[str, str, str, str]:
    """``(field, seed or targets file, completeness, failed robots)`` of an incomplete field."""
    params = "".join(f", {k}={v}" for k, v in e["params"].items())
    name = f"{e['field']} (job {e['job']}{params})"
    src = f"{e['targets_file']}, seed {e['seed']}" if e["targets_file"] else f"seed {e['seed']}"
    done = f"{pct(e['completeness'])} ({e['reached']}/{e['targets']})"
    return name, src, done, failed_text(e)


INCOMPLETE_HEADER = ("field", "seed / targets", "completeness", "failed robots", "reproduce")
INCOMPLETE_INTRO = (
    "fields missed targets. Each command plans that field alone with the batch's "
    "settings and reproduces it exactly (run it where the report was made; add "
    "--plot field.png to draw it, --json for the numbers)."
)


def _incomplete_md(r: dict) -> list[str]:
    lines = ["## Incomplete fields", ""]
    if not r["incomplete"]:
        return lines + ["None: every finished field reached all its targets.", ""]
    lines += [f"{len(r['incomplete'])} {INCOMPLETE_INTRO}", ""]
    lines += ["| " + " | ".join(INCOMPLETE_HEADER) + " |", "|---|---|---|---|---|"]
    for e in r["incomplete"]:
        cells = [*map(md_text, field_cells(e)), md_code(e["command"])]
        lines.append("| " + " | ".join(cells) + " |")
    return lines + [""]


def markdown_report(r: dict) -> str:
    """The whole report as Markdown (figures referenced by file name)."""
    lines = [
        f"# Batch report: {md_text(r['batch'])}",
        "",
        f"{r['fields_finished']} of {r['fields_total']} fields finished "
        f"(astrobot-mnf {md_text(r['package_version'])}); layout {md_code(r['layout'])}.",
        "",
    ]
    if r["command_line"]:
        lines += [f"Made by {md_code(r['command_line'])}.", ""]
    lines += ["| quantity | value |", "|---|---|"]
    lines += [f"| {q} | {v} |" for q, v in summary_rows(r)] + ["", timing_note(r), ""]
    lines += _incomplete_md(r)
    lines += ["## Failure reasons", ""]
    if r["failures"]:
        lines += ["| reason | robots |", "|---|---|"]
        lines += [f"| {md_text(k)} | {v} |" for k, v in r["failures"].items()]
    else:
        lines.append("None.")
    lines.append("")
    if r.get("local_planner"):
        lines += ["## Local planner", "", "| robots | count |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in r["local_planner"]] + [""]
    for name, rows in r["sweeps"].items():
        lines += [
            f"## Completeness versus {md_text(name)}",
            "",
            f"| {md_text(name)} | fields | incomplete | mean | median | 10 % | 90 % |",
            "|---|---|---|---|---|---|---|",
        ]
        for row in rows:
            value = "none" if row["value"] is None else md_text(row["value"])
            q = [pct(row.get(k)) for k in ("mean", "median", "p10", "p90")]
            lines.append(f"| {value} | {row['n']} | {row['incomplete']} | " + " | ".join(q) + " |")
        lines.append("")
    lines += ["## Figures", ""] + [f"![{md_text(f[:-4])}]({f})" for f in r["figures"]] + [""]
    return "\n".join(lines)
