"""The alpha sweep's table (text and Markdown) and its figure (:mod:`astrobot_mnf.paper.sweep`)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from astrobot_mnf.atomic import save_figure_atomic
from astrobot_mnf.paper.metrics import kinds_text
from astrobot_mnf.paper.tables import _ci


def setting_label(setting, paper_alpha: float) -> str:
    """``paper (7.41)``, ``solved`` or the fixed alpha."""
    if setting == "paper":
        return f"paper ({paper_alpha:.2f})"
    return "solved (per agent)" if setting == "solved" else f"{setting:g}"


def _num(x) -> str:
    return "-" if x is None else f"{x:.3f}"


def markdown(data: dict) -> str:
    """One Markdown table: a row per column and alpha setting, as in docs/paper-reproduction.md."""
    rows = [
        "| column | alpha | alpha median | completeness MNF, mean [95% CI] | MNF - DNF "
        "completeness, paired, mean [95% CI] | seeds complete MNF / DNF | kappa (paper def.), "
        "mean [95% CI] | kappa, the paper's Table 1 | kappa kinds exact/upper/lower/undef. | "
        "kappa bound medians upper / lower | contacts, limited / plain steps | completeness, "
        "plain steps |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for col in data["columns"]:
        for s in col["settings"]:
            rows.append(
                f"| {col['label']} | {setting_label(s['setting'], col['paper_alpha_dagger'])} | "
                f"{s['alpha_median']:.1f} | {_ci(s['completeness'], 4)} | "
                f"{_ci(s['completeness_minus_dnf'], 4)} | "
                f"{s['complete_seeds']} / {col['dnf_complete_seeds']} of {col['seeds']} | "
                f"{_ci(s['kappa_paper'])} | {col['paper_kappa']:.3f} | "
                f"{kinds_text(s['kappa_kinds'])} | "
                f"{_num(s['kappa_upper_bound_median'])} / {_num(s['kappa_lower_bound_median'])} | "
                f"{s['collisions']} / {s['plain_collisions']} | "
                f"{s['plain_completeness']['mean']:.4f} |"
            )
    return "\n".join(rows)


def format_sweep(data: dict) -> str:
    """Plain-text rendering of :func:`astrobot_mnf.paper.tables.run_sweep` output."""
    lines = [f"alpha sweep, Table 1 columns, normalized convention ({len(data['seeds'])} seeds)"]
    head = (
        f"  {'column':>7} {'alpha':>18} {'a med':>7} {'compl MNF':>9} {'all home':>9} "
        f"{'kappa (paper def.) 95% CI':>27} {'n':>3} {'contacts lim/plain':>18}"
    )
    for col in data["columns"]:
        lines.append(
            f" {col['label']}: paper kappa {col['paper_kappa']:.3f}, DNF completeness "
            f"{col['dnf_completeness']['mean']:.4f} ({col['dnf_complete_seeds']}/{col['seeds']} "
            "seeds all home)"
        )
        lines.append(head)
        for s in col["settings"]:
            label = setting_label(s["setting"], col["paper_alpha_dagger"])
            lines.append(
                f"  {col['label']:>7} {label:>18} {s['alpha_median']:>7.1f} "
                f"{s['completeness']['mean']:>9.4f} {s['complete_seeds']:>4}/{col['seeds']:<4} "
                f"{_ci(s['kappa_paper']):>27} {s['kappa_paper']['n']:>3} "
                f"{s['collisions']:>8} / {s['plain_collisions']:<7}"
            )
    lines.append(
        "kappa (paper def.) over the seeds where MNF and DNF both bring every agent home (n); "
        "contacts = contact-steps summed over seeds, with the tables' clearance-limited steps "
        "and with plain clipped steps."
    )
    return "\n".join(lines)


def figure(data: dict, path: str | Path) -> Path:
    """Completeness, plain-step contacts and kappa against alpha, a line per column.

    The fixed alphas are the line; the paper's alpha-dagger (square) and the
    per-agent solve (star, at its median alpha) are marked apart; dashed: the
    column's DNF completeness.
    """
    fig = Figure(figsize=(12, 3.8))
    axes = fig.subplots(1, 3)
    panels = (
        ("completeness MNF (mean)", lambda s: s["completeness"]["mean"]),
        ("contact-steps, plain steps (sum)", lambda s: s["plain_collisions"]),
        ("kappa (paper def., mean where exact)", lambda s: s["kappa_paper"]["mean"]),
    )
    for ax, (title, get) in zip(axes, panels, strict=True):
        for col in data["columns"]:
            fixed = [s for s in col["settings"] if s["setting"] not in ("paper", "solved")]
            xs = [s["alpha_median"] for s in fixed]
            ys = [get(s) for s in fixed]
            ys = [float("nan") if y is None else y for y in ys]
            (line,) = ax.plot(xs, ys, "o-", ms=3, label=col["label"])
            if title.startswith("completeness"):  # the column's DNF, for comparison
                ax.axhline(col["dnf_completeness"]["mean"], ls="--", lw=0.8, color=line.get_color())
            for s in col["settings"]:
                if s["setting"] in ("paper", "solved") and get(s) is not None:
                    marker = "s" if s["setting"] == "paper" else "*"
                    ax.plot(s["alpha_median"], get(s), marker, ms=9, color=line.get_color(),
                            mfc="none")  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel("alpha (per-agent solve: median)")
        ax.set_title(title, fontsize=9)
        if title.startswith("contact"):
            ax.set_yscale("symlog")
    axes[0].legend(fontsize=7, title="column (square: paper alpha, star: solved, dashed: DNF)",
                   title_fontsize=6)  # fmt: skip
    fig.suptitle(f"Table 1 MNF against alpha, normalized convention, {len(data['seeds'])} seeds")
    fig.tight_layout()
    save_figure_atomic(fig, path, dpi=110)
    return Path(path)
