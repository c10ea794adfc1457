"""The report section of an assignment batch: its numbers, Markdown and HTML pages.

An assignment batch (``astrobot-mnf assign-batch``) holds one row per catalog
density, method and field seed. The report groups the rows by density and method:
robots with a target, weight against its upper bound (gap), planned completeness,
collisions, rounds and wall time; and it pairs the ILP and greedy rows of the same
density and seed (the same catalog) to compare their weights. The figures are
``assigned_fraction.png`` and ``assignment_quality.png`` (:mod:`.report_figures`).

This module is the assignment kind's ``report`` (``astrobot_mnf.batch.kinds``):
:func:`draw` and :func:`headline`.
"""

from __future__ import annotations

from html import escape
from pathlib import Path

import numpy as np

from astrobot_mnf.viz import report_common as rc
from astrobot_mnf.viz import report_figures as rf
from astrobot_mnf.viz.report_common import pct, stats


def _idle_reasons(s: dict) -> list[str]:
    """The idle reasons the file counts (columns ``idle_<reason>``), in column order."""
    return [n[len("idle_") :] for n in s if n.startswith("idle_")]


def _counts(values) -> dict:
    keys, n = np.unique(values, return_counts=True)
    return {str(k): int(c) for k, c in zip(keys, n, strict=True)}


def _groups(s: dict):
    """``(density, method, mask)`` per density (ascending) and method (batch order)."""
    dens, meth = s["param_density"], s["param_method"]
    methods = list(dict.fromkeys(str(m) for m in meth))
    for d in sorted(set(dens.tolist())):
        for m in methods:
            sel = (dens == d) & (meth == m)
            if sel.any():
                yield float(d), m, sel


def _group_row(s: dict, d: float, m: str, sel: np.ndarray) -> dict:
    comp = s["planned_completeness"][sel]
    return {
        "density": d,
        "method": m,
        "catalogs": int(sel.sum()),
        "catalog": int(np.median(s["catalog"][sel])),
        "assigned_fraction": stats(s["assigned_fraction"][sel]),
        "assigned": stats(s["assigned"][sel]),
        "weight": stats(s["weight"][sel]),
        "weight_upper_bound": stats(s["weight_upper_bound"][sel]),
        "gap": stats(s["gap"][sel]),
        "planned_completeness": stats(comp),
        "planned": int(np.isfinite(comp).sum()),
        "collisions": int(np.maximum(s["collisions"][sel], 0).sum()),
        "rounds_max": int(s["rounds"][sel].max()),
        "given_up": int(s["given_up"][sel].sum()),
        "wall_s": stats(s["wall_s"][sel]),
        "status": _counts(s["status"][sel]),
        "idle": {
            r: int(s[f"idle_{r}"][sel].sum()) for r in _idle_reasons(s) if s[f"idle_{r}"][sel].any()
        },
    }


def paired(s: dict) -> dict:
    """ILP against greedy on the same catalogs (same density and field seed).

    Returns
    -------
    dict
        ``pairs``, ``ilp_ge_greedy`` (pairs where the ILP weight is at least
        greedy's, to 1e-9) and per density the greedy/ILP weight ratios.
    """
    by: dict = {}
    for i in range(len(s["job"])):
        key = (float(s["param_density"][i]), int(s["seed"][i]))
        by.setdefault(key, {})[str(s["param_method"][i])] = float(s["weight"][i])
    both = {k: v for k, v in by.items() if "ilp" in v and "greedy" in v}
    ratios: dict = {}
    for (d, _), v in sorted(both.items()):
        ratios.setdefault(d, []).append(v["greedy"] / v["ilp"] if v["ilp"] > 0 else np.nan)
    return {
        "pairs": len(both),
        "ilp_ge_greedy": sum(v["ilp"] >= v["greedy"] - 1e-9 for v in both.values()),
        "ratio": [{"density": d, **stats(r)} for d, r in ratios.items()],
    }


def assignment_facts(batch) -> dict:
    """The numbers of an assignment batch's report (JSON-ready).

    Parameters
    ----------
    batch : astrobot_mnf.store.batch_read.Batch
        An assignment batch with finished jobs.
    """
    s = batch.summary
    spec = batch.attrs.get("spec", {})
    return {
        "kind": batch.kind,
        "robots": int(s["robots"][0]),
        "assign": spec.get("assign", {}),
        "groups": [_group_row(s, d, m, sel) for d, m, sel in _groups(s)],
        "paired": paired(s),
        "collisions": int(np.maximum(s["collisions"], 0).sum()),
        "unexplained_idle": int(s["idle_unexplained"].sum()),
        "wall_s_per_job": stats(s["wall_s"]),
    }


GROUP_HEADER = (
    "targets / robot",
    "catalog",
    "method",
    "catalogs",
    "robots with a target",
    "weight (mean)",
    "gap (max)",
    "planned completeness (min)",
    "collisions",
    "rounds (max)",
    "wall s (median)",
)


def _range(st: dict, scale=100.0) -> str:
    if not st.get("n"):
        return "n/a"
    lo, hi = st["min"] * scale, st["max"] * scale
    span = f" ({lo:.1f}-{hi:.1f})" if hi - lo >= 0.05 else ""
    return f"{st['mean'] * scale:.1f} %{span}"


def group_cells(g: dict) -> tuple:
    """One row of the density x method table, as text cells (:data:`GROUP_HEADER`)."""
    comp = g["planned_completeness"]
    return (
        f"{g['density']:g}",
        str(g["catalog"]),
        g["method"],
        str(g["catalogs"]),
        _range(g["assigned_fraction"]),
        f"{g['weight']['mean']:.1f}",
        pct(g["gap"]["max"]),
        pct(comp["min"]) if comp.get("n") else "not planned",
        str(g["collisions"]),
        str(g["rounds_max"]),
        f"{g['wall_s']['median']:.2f}",
    )


def paired_text(r: dict) -> str:
    """One sentence on ILP versus greedy over the paired catalogs."""
    p = r["paired"]
    if not p["pairs"]:
        return "No catalog was solved by both methods."
    worst = min((x["min"] for x in p["ratio"] if x.get("n")), default=float("nan"))
    return (
        f"ILP weight >= greedy weight on {p['ilp_ge_greedy']} of {p['pairs']} catalogs "
        f"solved by both; greedy reaches {100 * worst:.1f} % of the ILP weight at worst."
    )


def idle_rows(r: dict) -> list[tuple]:
    """``(targets / robot, method, idle robots by reason)`` per group with idle robots."""
    return [
        (f"{g['density']:g}", g["method"], ", ".join(f"{k} {v}" for k, v in g["idle"].items()))
        for g in r["groups"]
        if g["idle"]
    ]


def draw(batch, batch_path, out: Path) -> dict:
    """Write the report of an assignment batch into ``out``: tables and two figures.

    Parameters
    ----------
    batch : astrobot_mnf.store.batch_read.Batch
        An assignment batch with finished jobs.
    batch_path : str or Path
        Its file, as the report names it.
    out : Path
        An existing directory.

    Returns
    -------
    dict
        The ``report.json`` dictionary.
    """
    report = {**rc.header(batch, batch_path), **assignment_facts(batch)}
    report["layout"] = str(batch.attrs.get("layout", {}).get("name") or "layout")
    s = batch.summary
    figs = [
        ("assigned_fraction.png", rf.assigned_fraction_figure(s, report["paired"]["ratio"])),
        ("assignment_quality.png", rf.assignment_quality_figure(s)),
    ]
    for fname, fig in figs:
        rf.save(fig, out / fname)
    report["figures"] = [f for f, _ in figs]
    return rc.write(report, out, assignment_markdown, assignment_html)


def headline(report: dict, outdir) -> str:
    """The line ``astrobot-mnf report`` prints about an assignment batch's report."""
    p = report["paired"]
    return (
        f"{outdir}: {len(report['figures'])} figures, report.md, report.html, report.json "
        f"({report['fields_finished']} catalogs, {len(report['groups'])} density x method "
        f"groups, ILP >= greedy on {p['ilp_ge_greedy']} of {p['pairs']} pairs)"
    )


def assignment_intro(r: dict) -> str:
    """The first paragraph of an assignment batch's report."""
    return (
        f"{r['fields_finished']} of {r['fields_total']} catalogs assigned "
        f"(astrobot-mnf {r['package_version']}); layout {r['layout']}, {r['robots']} robots. "
        "Each catalog is uniform over the focal plane with integer weights 1-3, drawn "
        "from its field seed; the ILP and greedy rows of one density share their catalogs."
    )


def _md_table(header, rows) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(map(rc.md_text, row)) + " |" for row in rows] + [""]


def assignment_markdown(r: dict) -> str:
    """The report of an assignment batch as Markdown (figures referenced by file name)."""
    lines = [f"# Assignment batch report: {rc.md_text(r['batch'])}", "", assignment_intro(r), ""]
    if r["command_line"]:
        lines += [f"Made by {rc.md_code(r['command_line'])}.", ""]
    lines += _md_table(GROUP_HEADER, [group_cells(g) for g in r["groups"]])
    lines += [
        paired_text(r),
        f"Collisions in the planned assignments: {r['collisions']}; robots idle "
        f"without an explanation: {r['unexplained_idle']}.",
        "",
        "## Idle robots and why",
        "",
    ]
    lines += _md_table(("targets / robot", "method", "idle robots (summed)"), idle_rows(r))
    lines += ["## Figures", ""] + [f"![{f[:-4]}]({f})" for f in r["figures"]] + [""]
    return "\n".join(lines)


def assignment_html(r: dict, outdir) -> str:
    """The report of an assignment batch as one self-contained HTML page.

    Parameters
    ----------
    r : dict
        The report dictionary of an assignment batch (:func:`draw`).
    outdir : str or Path
        Where the figures were written.
    """
    out = Path(outdir)
    title = f"Assignment batch report: {r['batch']}"
    made = f"<p class='note'>Made by <code>{escape(r['command_line'])}</code></p>"
    body = [
        f"<h1>{escape(title)}</h1>",
        f"<p>{escape(assignment_intro(r))}</p>",
        made if r["command_line"] else "",
        rc.html_table(GROUP_HEADER, [group_cells(g) for g in r["groups"]]),
        f"<p>{escape(paired_text(r))} Collisions in the planned assignments: "
        f"{r['collisions']}; idle robots without an explanation: {r['unexplained_idle']}.</p>",
        *[rc.html_img(out / f) for f in r["figures"]],
        "<h2>Idle robots and why</h2>",
        rc.html_table(("targets / robot", "method", "idle robots (summed)"), idle_rows(r)),
    ]
    return rc.html_page(title, body)
