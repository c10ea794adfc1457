"""The batch report's figures (``matplotlib.figure.Figure`` only: no pyplot state).

Rules every figure follows: a percentage axis never runs past 100 %; robot and field
counts sit on integer ticks; a rare bad field stays visible next to many good ones
(log counts, or one point per field).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import (
    FixedLocator,
    FormatStrFormatter,
    LogLocator,
    MaxNLocator,
    NullFormatter,
    NullLocator,
)

from astrobot_mnf.atomic import save_figure_atomic

GOOD, BAD, MEAN = "0.6", "tab:red", "tab:blue"


def _finite(x) -> np.ndarray:
    """The finite values of ``x`` (an edited file's NaN would stop a histogram)."""
    x = np.asarray(x, dtype=float)
    return x[np.isfinite(x)]


def save(fig: Figure, path) -> None:
    """Lay out and write ``fig`` as PNG, atomically."""
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=100, format="png")


def _percent_axis(ax, values_pct) -> None:
    """Y limits for percentages: top exactly 100, bottom a little below the lowest value."""
    v = np.asarray(values_pct, dtype=float)
    v = v[np.isfinite(v)]
    lo = float(v.min()) if v.size else 0.0
    if lo >= 100.0:  # nothing below 100 %: a plain range, not a magnified sliver
        ax.set_ylim(95.0, 100.0)
    else:
        span = max(100.0 - lo, 0.5)
        ax.set_ylim(max(0.0, lo - 0.08 * span), 100.0)
    ax.set_ylabel("completeness (%)")


def _log_counts(ax, x, counts, color, width=0.8) -> None:
    """Bars on a log count axis, each labelled with its count (a count of 1 stays visible)."""
    ax.bar(x, counts, width=width, color=color, edgecolor="white")
    ax.set_yscale("log")
    top = max(int(np.max(counts)), 1) if len(counts) else 1
    ax.set_ylim(0.7, top * 3.0)
    # Plain integer labels at 1, 2, 5, 10, ... (the default log labels read 10^0).
    ticks = [m * 10**e for e in range(len(str(top)) + 1) for m in (1, 2, 5) if m * 10**e <= top * 3]
    ax.yaxis.set_major_locator(FixedLocator(ticks))
    ax.yaxis.set_major_formatter(FormatStrFormatter("%d"))
    ax.yaxis.set_minor_locator(NullLocator())
    for xi, c in zip(x, counts, strict=True):
        if c:
            ax.text(xi, c * 1.1, str(int(c)), ha="center", va="bottom", fontsize=8)


def completeness_figure(summary: dict, incomplete: list) -> Figure:
    """Failed robots per field (log counts) and completeness of every field (strip)."""
    fig = Figure(figsize=(11, 4))
    a1, a2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1, 1.6]})
    n_failed = np.asarray(summary["n_failed"], dtype=int)
    k = np.arange(int(n_failed.max()) + 1 if n_failed.size else 1)
    counts = np.bincount(n_failed, minlength=len(k))
    _log_counts(a1, k, counts, color=MEAN)
    a1.set_xlim(-0.6, max(len(k) - 1, 5) + 0.6)  # one bar stays a bar, not the whole axis
    a1.xaxis.set_major_locator(
        FixedLocator(k) if len(k) <= 12 else MaxNLocator(integer=True, min_n_ticks=1)
    )
    a1.set_xlabel("robots that missed their target")
    a1.set_ylabel("fields (log scale)")
    a1.set_title(f"Failed robots per field ({len(n_failed)} fields)")

    jobs = np.asarray(summary["job"])
    pct = 100 * np.asarray(summary["completeness"], dtype=float)
    bad = ~(pct >= 100.0)
    a2.scatter(jobs[~bad], pct[~bad], s=9, color=GOOD, label="complete", clip_on=False)
    if bad.any():
        a2.scatter(jobs[bad], pct[bad], s=30, color=BAD, label="incomplete", clip_on=False)
    else:
        a2.text(0.5, 0.5, f"all {len(pct)} fields at 100 %", ha="center", transform=a2.transAxes)
    for e in incomplete[:40]:  # label the bad fields (beyond 40 the list in the text does)
        if e["completeness"] is not None:
            a2.annotate(
                str(e["job"]),
                (e["job"], 100 * e["completeness"]),
                textcoords="offset points",
                xytext=(4, -3),
                fontsize=7,
                color=BAD,
            )
    _percent_axis(a2, pct)
    a2.xaxis.set_major_locator(MaxNLocator(integer=True))
    a2.set_xlabel("field (job number)")
    a2.set_title(f"Completeness per field: {int(bad.sum())} incomplete")
    a2.legend(loc="best", fontsize=8)
    return fig


def timing_figure(timing, summary: dict) -> Figure:
    """Per robot: start time and moving time; per field: motion time."""
    fig = Figure(figsize=(12, 3.8))
    a1, a2, a3 = fig.subplots(1, 3)
    if timing.source:
        a1.hist(_finite(timing.start_s), bins=40, color="tab:purple", edgecolor="white")
        a2.hist(_finite(timing.moving_s), bins=40, color="tab:olive", edgecolor="white")
        for ax in (a1, a2):
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
            ax.set_ylabel("robots")
    else:
        for ax in (a1, a2):
            ax.text(
                0.5,
                0.5,
                "not stored in this file:\nrerun the batch with this version\nor --keep-paths",
                ha="center",
                va="center",
                transform=ax.transAxes,
            )
            ax.yaxis.set_major_locator(NullLocator())
    a1.set_xlabel("time the robot starts moving (s)")
    a1.set_title("Start of motion (robots that reach)")
    a2.set_xlabel("time from its start to its arrival (s)")
    a2.set_title("Moving time per robot")
    a3.hist(_finite(summary["motion_time_s"]), bins=30, color="tab:green", edgecolor="white")
    a3.yaxis.set_major_locator(MaxNLocator(integer=True))
    a3.set_xlabel("field motion time (s)")
    a3.set_ylabel("fields")
    a3.set_title("Motion time per field")
    return fig


def _band(ax, t, rows, color, label) -> None:
    if not len(rows):
        return
    pct = 100 * np.asarray(rows)
    ax.fill_between(t, *np.percentile(pct, [10, 90], axis=0), color=color, alpha=0.2, lw=0)
    ax.plot(t, pct.mean(axis=0), color=color, lw=2, label=label)


def progress_figure(timeline) -> Figure:
    """Completeness versus time: mean over fields (lines) and 10-90 % range (bands)."""
    fig = Figure(figsize=(7.5, 4))
    ax = fig.subplots()
    t = timeline.t_s
    _band(ax, t, timeline.started, "tab:purple", "started moving")
    _band(ax, t, timeline.travel, "tab:orange", "joint travel done (mean over robots)")
    _band(ax, t, timeline.on_target, MEAN, "on target (arrived)")
    ax.set_ylim(0, 100)
    ax.set_xlim(0, float(t[-1]) if len(t) and t[-1] > 0 else 1.0)
    ax.set_xlabel("time since the start of the motion (s)")
    ax.set_ylabel("robots with a target (%)")
    ax.set_title("Completeness versus time (mean over fields, 10-90 % band)")
    ax.legend(loc="upper left", fontsize=8)
    return fig


def sweep_figure(name: str, values: list, masks: list, completeness) -> Figure:
    """Completeness of every field per swept value (jittered points) and the mean.

    ``masks[i]`` selects the fields of ``values[i]``.
    """
    fig = Figure(figsize=(6.5, 4))
    ax = fig.subplots()
    rng = np.random.default_rng(0)  # fixed jitter: the same file draws the same figure
    pct = 100 * np.asarray(completeness, dtype=float)
    means = []
    for x, sel in enumerate(masks):
        c = pct[np.asarray(sel, dtype=bool)]
        good = c >= 100.0
        jit = x + rng.uniform(-0.18, 0.18, c.size)
        ax.scatter(jit[good], c[good], s=9, color=GOOD, clip_on=False)
        ax.scatter(jit[~good], c[~good], s=22, color=BAD, clip_on=False, zorder=3)
        means.append(np.nanmean(c) if c.size else np.nan)
    ax.plot(np.arange(len(values)), means, "o-", color=MEAN, label="mean", zorder=4)
    ax.xaxis.set_major_locator(FixedLocator(np.arange(len(values))))
    ax.set_xticklabels(["none" if v is None else str(v) for v in values])
    _percent_axis(ax, pct)
    ax.set_xlabel(name)
    ax.set_title(f"Completeness versus {name} (one point per field)")
    ax.legend(loc="best", fontsize=8)
    return fig


def motion_figure(summary: dict) -> Figure:
    """Exported motion of a trajectory batch, per field: motion / lower bound
    (histogram, the raw plan's outlined), exported motion time vs the lower bound, and
    the export's wall time vs the planning's."""
    fig = Figure(figsize=(15, 4))
    a1, a2, a3 = fig.subplots(1, 3)
    ratio, raw = _finite(summary["executed_ratio"]), _finite(summary["raw_ratio"])
    both = np.r_[ratio, raw]
    lo, hi = (float(both.min()), float(both.max())) if both.size else (1.0, 1.1)
    bins = np.linspace(lo, max(hi, lo + 1e-3), 25)
    a1.hist(raw, bins=bins, histtype="step", color="0.4", lw=1.5, label="raw plan")
    a1.hist(ratio, bins=bins, color="tab:green", alpha=0.8, edgecolor="white", label="exported")
    a1.yaxis.set_major_locator(MaxNLocator(integer=True))
    a1.set_xlabel("motion time / lower bound")
    a1.set_ylabel("fields")
    a1.set_title("Motion time over its lower bound")
    a1.legend(loc="best", fontsize=8)
    ok = np.asarray(summary["export_verified"], dtype=bool)
    lb = np.asarray(summary["lower_bound_s"], dtype=float)
    _pairs(a2, lb, np.asarray(summary["executed_motion_s"], dtype=float), ok, "= lower bound")
    a2.set_xlabel("lower bound (s)")
    a2.set_ylabel("exported motion time (s)")
    a2.set_title("Exported motion time vs lower bound")
    plan = np.asarray(summary["wall_s"], dtype=float)
    _pairs(a3, plan, np.asarray(summary["export_wall_s"], dtype=float), ok, "= planning time")
    a3.set_xlabel("planning wall time (s)")
    a3.set_ylabel("export wall time (s)")
    a3.set_title("Cost of the export per field")
    return fig


def _pairs(ax, x, y, ok, diagonal: str) -> None:
    """One point per field (red: export not verified) and the line ``y = x``."""
    ax.scatter(x[ok], y[ok], s=14, color="tab:green", label="verified")
    if (~ok).any():
        ax.scatter(x[~ok], y[~ok], s=26, color=BAD, label="not verified", zorder=3)
    span = _finite(np.r_[x, y])
    lo, hi = (float(span.min()), float(span.max())) if span.size else (0.0, 1.0)
    pad = max(hi - lo, 1e-3 * max(hi, 1.0)) * 0.08
    lo, hi = max(lo - pad, 0.0), hi + pad
    ax.plot([lo, hi], [lo, hi], color="0.5", lw=1, label=diagonal)
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.legend(loc="upper left", fontsize=8)


def failures_figure(failures: dict) -> Figure:
    """Failure reasons, robots summed over fields (integer ticks)."""
    fig = Figure(figsize=(6, 3))
    ax = fig.subplots()
    if failures:
        names, counts = list(failures)[::-1], list(failures.values())[::-1]
        ax.barh(names, counts, color=BAD)
        for y, c in enumerate(counts):
            ax.text(c, y, f" {c}", va="center", fontsize=8)
        ax.set_xlim(0, max(counts) * 1.15)
    else:
        ax.text(0.5, 0.5, "no failures", ha="center", va="center", transform=ax.transAxes)
        ax.yaxis.set_major_locator(NullLocator())
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("robots (summed over fields)")
    ax.set_title("Failure reasons")
    return fig


_METHOD_STYLE = {"ilp": ("o-", "tab:blue"), "greedy": ("s--", "tab:orange")}


def _by_method(summary: dict, key: str, scale: float = 1.0, agg=np.mean):
    """Per method: densities, per-density ``agg`` (mean), and every (density, value) point."""
    dens = np.asarray(summary["param_density"], dtype=float)
    meth = np.asarray(summary["param_method"]).astype(str)
    vals = scale * np.asarray(summary[key], dtype=float)
    for m in dict.fromkeys(meth.tolist()):
        sel = (meth == m) & np.isfinite(vals)
        d = np.unique(dens[sel])
        mean = np.array([agg(vals[sel & (dens == x)]) for x in d])
        yield m, d, mean, dens[sel], vals[sel]


def _density_axis(ax, ylabel: str, summary: dict) -> None:
    """Log density axis ticked at the batch's densities, labelled plainly (0.5, 2, 10)."""
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(FixedLocator(np.unique(summary["param_density"])))
    ax.xaxis.set_major_formatter(FormatStrFormatter("%g"))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xlabel("catalog targets per robot")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


def _method_lines(ax, summary: dict, key: str, scale: float = 1.0, agg=np.mean) -> None:
    """``agg`` per density (line) and every catalog (small points), one colour per method."""
    for m, d, mean, x, y in _by_method(summary, key, scale, agg):
        style, color = _METHOD_STYLE.get(m, ("^-", "tab:green"))
        ax.scatter(x, y, s=8, color=color, alpha=0.5, clip_on=False)
        ax.plot(d, mean, style, color=color, label=m)
    if ax.lines:
        ax.legend(loc="best", fontsize=8)


def assigned_fraction_figure(summary: dict, ratios: list) -> Figure:
    """Robots with a target vs density per method, and greedy/ILP weight on paired catalogs.

    ``ratios`` is ``[{"density", "min", "median", "max", ...}, ...]`` (the report's
    ``paired["ratio"]``).
    """
    fig = Figure(figsize=(11, 4))
    a1, a2 = fig.subplots(1, 2)
    _method_lines(a1, summary, "assigned_fraction", 100.0)
    _density_axis(a1, "robots with a target (%)", summary)
    a1.set_ylim(0, 100)
    a1.set_title("Assigned fraction versus catalog density (mean, every catalog)")
    if ratios:
        d = np.array([r["density"] for r in ratios])
        med = np.array([r["median"] for r in ratios])
        lo = med - np.array([r["min"] for r in ratios])
        hi = np.array([r["max"] for r in ratios]) - med
        a2.errorbar(d, med, yerr=[lo, hi], fmt="o-", capsize=3, color=MEAN)
        a2.axhline(1.0, color="0.5", lw=0.8)
    else:
        a2.text(0.5, 0.5, "needs both methods", ha="center", transform=a2.transAxes)
    _density_axis(a2, "greedy weight / ILP weight", summary)
    a2.set_title("Greedy against ILP, same catalogs (median, min-max)")
    return fig


def assignment_quality_figure(summary: dict) -> Figure:
    """Per method vs density: gap to the upper bound, planned completeness, wall time."""
    fig = Figure(figsize=(13, 3.8))
    a1, a2, a3 = fig.subplots(1, 3)
    _method_lines(a1, summary, "gap", 100.0)
    _density_axis(a1, "gap to the upper bound (%)", summary)
    a1.set_ylim(bottom=0)
    a1.set_title("Weight against its upper bound")
    pct = 100 * np.asarray(summary["planned_completeness"], dtype=float)
    if np.isfinite(pct).any():
        _method_lines(a2, summary, "planned_completeness", 100.0)
        _percent_axis(a2, pct)
    else:
        a2.text(0.5, 0.5, "not planned (--no-plan)", ha="center", transform=a2.transAxes)
    _density_axis(a2, "planned completeness (%)", summary)
    a2.set_title("The assignment, planned")
    _method_lines(a3, summary, "wall_s", agg=np.median)
    _density_axis(a3, "wall time per catalog (s)", summary)
    a3.set_yscale("log")
    a3.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    a3.yaxis.set_major_formatter(FormatStrFormatter("%g"))
    a3.yaxis.set_minor_formatter(NullFormatter())
    a3.set_title("Build + solve + plan (median, every catalog)")
    return fig


#: Incomplete fields that get a zoomed figure (``field_JOB.png``); the rest are named.
MAX_FIELD_FIGURES = 12


def incomplete_field_figure(layout, data: dict, entry: dict) -> Figure:
    """One incomplete field: the whole field (failed robots ringed) and a zoom panel per
    failed robot with its blockers and nearby obstacles.

    ``data`` is the stored field (:meth:`Batch.field`, angles in degrees); without
    ``paths`` (no ``--keep-paths``) robots are drawn in the target configuration and the
    panels say that the failed robots' final positions were not stored.
    """
    from astrobot_mnf.viz.zoom import FieldView, failure_figure

    view = FieldView.of_stored(layout, data)
    pct = "n/a" if entry["completeness"] is None else f"{100 * entry['completeness']:.2f} %"
    where = "final" if view.final_known else "target"
    title = f"job {entry['job']} (seed {entry['seed']}): {pct}, {where} configuration"
    return failure_figure(view, title)
