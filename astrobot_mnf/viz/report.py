"""``make_report``: what a survey planner needs from a batch file, as PNG, Markdown,
one self-contained HTML page and JSON.

- ``completeness.png``: failed robots per field (log counts) and every field's
  completeness (one point per field, incomplete fields labelled).
- ``convergence.png``: per robot, when it starts moving and how long it moves until
  it arrives; per field, the motion time.
- ``progress.png``: completeness versus time (fraction of the targeted robots that
  have started, are on target, and (kept paths only) the mean fraction of joint
  travel done).
- ``completeness_vs_<name>.png``: per swept setting, every field's completeness.
- ``failures.png``: failure reasons summed over fields.
- ``field_JOB.png`` per incomplete field (the first 12): the field, its failed robots
  ringed, and a zoom panel per failed robot (its blockers, nearby obstacles, its missed
  target; the final configuration with ``--keep-paths``, else the target one).
- ``report.md``, ``report.html``, ``report.json``: the summary table, the incomplete
  fields (seed or targets file, failed robots with reasons and blocking neighbours,
  the command that plans that field alone) and the figures.

That is the section of a field batch: this module is the field kind's ``report``
(:func:`draw`, :func:`headline`; see ``astrobot_mnf.batch.kinds``). :func:`make_report`
draws the section of the batch file's kind: an assignment batch (``astrobot-mnf
assign-batch``) gets its own page instead, the density x method table (robots with a
target, weight, gap, planned completeness, collisions, rounds, wall time), ILP against
greedy on the same catalogs, idle robots by reason, ``assigned_fraction.png`` and
``assignment_quality.png`` (:mod:`.report_assignment`).

The pieces: :mod:`.report_data` (numbers), :mod:`.report_repro` (reproduce commands),
:mod:`.report_figures`, :mod:`.report_md`, :mod:`.report_html`, and what every section
shares, :mod:`.report_common`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from astrobot_mnf.batch import kinds
from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_check import check_columns
from astrobot_mnf.store.batch_read import load_batch
from astrobot_mnf.viz import report_common as rc
from astrobot_mnf.viz import report_figures as rf
from astrobot_mnf.viz.report_common import stats
from astrobot_mnf.viz.report_data import collect
from astrobot_mnf.viz.report_html import html_report
from astrobot_mnf.viz.report_md import markdown_report
from astrobot_mnf.viz.report_repro import layout_argument


def sweep_values(col) -> list:
    """The distinct values of a swept column, sorted; a swept ``None`` (NaN) is ``None``."""
    values: list = []
    for x in col.tolist():
        x = None if isinstance(x, float) and x != x else x
        if x not in values:
            values.append(x)
    try:
        return sorted(values, key=lambda v: (v is not None, v))
    except TypeError:  # mixed kinds: keep the batch's order
        return values


def sweep_mask(col, value) -> np.ndarray:
    """Fields of a swept column with this value (``None`` matches the NaN it is stored as)."""
    col = np.asarray(col)
    if value is None:
        return np.isnan(col) if col.dtype.kind == "f" else np.zeros(len(col), dtype=bool)
    return col == value


def _sweeps(batch) -> dict:
    s = batch.summary
    out = {}
    for name in batch.sweep_names:
        col = s[f"param_{name}"]
        rows = []
        for v in sweep_values(col):
            sel = sweep_mask(col, v)
            rows.append(
                {
                    "value": v,
                    "incomplete": int((~(s["completeness"][sel] >= 1.0)).sum()),
                    **stats(s["completeness"][sel]),
                }
            )
        out[name] = rows
    return out


def _curve_points(timeline, fractions=(0.25, 0.5, 0.75, 0.9, 1.0)) -> list:
    """Mean on-target / started percentages at a few times (fractions of the longest field)."""
    t = timeline.t_s
    rows = []
    for f in fractions:
        i = int(round(f * (len(t) - 1)))
        row = {"t_s": float(t[i]), "on_target_pct": float(100 * timeline.on_target[:, i].mean())}
        if len(timeline.started):
            row["started_pct"] = float(100 * timeline.started[:, i].mean())
        if len(timeline.travel):
            row["travel_done_pct"] = float(100 * timeline.travel[:, i].mean())
        rows.append(row)
    return rows


def _figures(batch, facts, out: Path) -> list:
    s = batch.summary
    figs = [
        ("completeness.png", rf.completeness_figure(s, facts.incomplete)),
        ("convergence.png", rf.timing_figure(facts.timing, s)),
        ("progress.png", rf.progress_figure(facts.timeline)),
    ]
    taken = {f for f, _ in figs} | {"failures.png"}
    for name in batch.sweep_names:
        col = s[f"param_{name}"]
        values = sweep_values(col)
        masks = [sweep_mask(col, v) for v in values]
        fig = rf.sweep_figure(name, values, masks, s["completeness"])
        # the swept name comes from the file: never a path (``../x``, ``a/b``)
        figs.append((rc.unique_name(f"completeness_vs_{rc.name_part(name)}.png", taken), fig))
    figs.append(("failures.png", rf.failures_figure(batch.failures())))
    for fname, fig in figs:
        rc.save_png(fig, out, fname)
    return [f for f, _ in figs] + _field_figures(batch, facts.incomplete, out)


def _field_figures(batch, incomplete: list, out: Path) -> list:
    """``field_JOB.png`` per incomplete field (the first ``MAX_FIELD_FIGURES``): the field
    and a zoom panel per failed robot. Each entry gets ``figure`` (its file) or ``note``
    (why there is none)."""
    from astrobot_mnf.layout import layout_from_dict

    if not incomplete:
        return []
    try:
        layout = layout_from_dict(batch.attrs.get("layout", {}))
    except (InputError, KeyError, TypeError, ValueError) as exc:
        for e in incomplete:
            e["note"] = f"no field figure: the batch's layout cannot be rebuilt ({exc})"
        return []
    names = []
    for k, e in enumerate(incomplete):
        if k >= rf.MAX_FIELD_FIGURES:
            e["note"] = f"no field figure (only the first {rf.MAX_FIELD_FIGURES} are drawn)"
            continue
        data = batch.field(e["job"])
        if not np.array_equal(np.asarray(data["robot_ids"]), layout.arrays.ids):
            e["note"] = "no field figure: the field's robots differ from the layout's"
            continue
        name = f"field_{int(e['job'])}.png"
        rc.save_png(rf.incomplete_field_figure(layout, data, e), out, name)
        e["figure"] = name
        names.append(name)
    return names


def make_report(batch_path, outdir) -> dict:
    """Write the report of a batch file into ``outdir``.

    Parameters
    ----------
    batch_path : str or Path
        A batch HDF5 file (finished fields are reported; a partial batch is fine).
    outdir : str or Path
        Created if needed; receives the PNG figures, ``report.md``, ``report.html``,
        ``report.json`` and, when the batch's layout is not a bundled one, the
        ``layout.json`` the reproduce commands name (an assignment batch: its page,
        see the module notes).

    Returns
    -------
    dict
        The JSON summary (also written to ``report.json``).

    Raises
    ------
    InputError
        Unreadable file, no finished field in it, or a kind no section draws.
    """
    return report_and_headline(batch_path, outdir)[0]


def report_and_headline(batch_path, outdir) -> tuple[dict, str]:
    """:func:`make_report`, and the line ``astrobot-mnf report`` prints about it.

    The batch file's kind chooses the section (its ``draw`` and ``headline``).
    """
    batch = load_batch(batch_path)
    kind = kinds.get(batch.kind, str(batch_path))
    check_columns(batch, kind.columns)  # a file edited, or a wrong kind attribute
    if len(batch.summary["job"]) == 0:
        raise InputError(f"{batch_path}: no finished field to report on")
    section = kind.report_section()
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    report = section.draw(batch, batch_path, out)
    return report, section.headline(report, outdir)


def local_planner(s: dict) -> list[tuple[str, int]]:
    """Rows of the "solved locally / proven unreachable / still failing" table from the
    summary columns ``s`` (empty for a batch file written before the residual stage)."""
    if "n_unreachable" not in s:
        return []
    unreachable = int(s["n_unreachable"].sum())
    return [
        ("solved locally", int(s["local_solved"].sum())),
        ("proven unreachable", unreachable),
        ("still failing", int(s["n_failed"].sum()) - unreachable),
        ("fields that ran the local stage", int((s["local_wall_s"] > 0).sum())),
    ]


def draw(batch, batch_path, out: Path) -> dict:
    """Write the report of a field batch into ``out`` (see the module notes).

    Parameters
    ----------
    batch : astrobot_mnf.store.batch_read.Batch
        A field batch with finished fields.
    batch_path : str or Path
        Its file, as the report names it.
    out : Path
        An existing directory.

    Returns
    -------
    dict
        The ``report.json`` dictionary.
    """
    s = batch.summary
    layout_arg = layout_argument(batch.attrs.get("layout", {}), out)
    facts = collect(batch, layout_arg)
    tm = facts.timing
    report = {
        **rc.header(batch, batch_path),
        "layout": layout_arg,
        "completeness": stats(s["completeness"]),
        "fields_complete": int((s["completeness"] >= 1.0).sum()),
        "fields_incomplete": len(facts.incomplete),
        "steps": stats(s["steps"]),
        "motion_time_s": stats(s["motion_time_s"]),
        "robot_start_s": stats(tm.start_s),
        "robot_moving_s": stats(tm.moving_s),
        "robot_arrival_s": stats(tm.arrival_s),
        "robots_arriving_in_last_step": tm.at_end,
        "start_times_from": tm.source,
        "completeness_vs_time": _curve_points(facts.timeline),
        "wall_s_per_field": stats(s["wall_s"]),
        "collisions": int(s["collisions"].sum()),
        "direction": str(batch.attrs.get("spec", {}).get("config", {}).get("direction", "")),
        "failures": batch.failures(),
        "local_planner": local_planner(s),
        "sweeps": _sweeps(batch),
        "incomplete": facts.incomplete,
    }
    report["figures"] = _figures(batch, facts, out)
    return rc.write(report, out, markdown_report, html_report)


def headline(report: dict, outdir) -> str:
    """The line ``astrobot-mnf report`` prints about a field batch's report."""
    c = report["completeness"]  # no mean when no field has one (NaN in every row)
    mean = f"{100 * c['mean']:.2f} %" if c.get("n") else "n/a"
    return (
        f"{outdir}: {len(report['figures'])} figures, report.md, report.html, report.json "
        f"({report['fields_finished']} fields, mean completeness {mean}, "
        f"{report['fields_incomplete']} incomplete)"
    )
