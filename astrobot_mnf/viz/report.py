"""``make_report``: figures, Markdown and JSON summary of a batch file.

Figures (PNG, matplotlib Agg): completeness distribution, convergence-time
distribution (per field and per robot), completeness versus each swept setting (mean
with the 10-90 % range over the paired fields) and failure reasons.
"""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
from matplotlib.figure import Figure

from astrobot_mnf.errors import InputError
from astrobot_mnf.store.batch_file import load_batch


def _stats(x) -> dict:
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return {"n": 0}
    q = np.percentile(x, [0, 10, 50, 90, 100])
    return {
        "n": int(x.size),
        "mean": float(x.mean()),
        "std": float(x.std()),
        "min": float(q[0]),
        "p10": float(q[1]),
        "median": float(q[2]),
        "p90": float(q[3]),
        "max": float(q[4]),
    }


def _robot_convergence_steps(path, jobs) -> np.ndarray:
    out = []
    with h5py.File(path, "r") as f:
        for j in jobs:
            c = f["fields"][f"{int(j):06d}"]["convergence_step"][()]
            out.append(c[c >= 0])
    return np.concatenate(out) if out else np.zeros(0)


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def make_report(batch_path, outdir) -> dict:
    """Write the report of a batch file into ``outdir``.

    Parameters
    ----------
    batch_path : str or Path
        A batch HDF5 file (finished fields are reported; a partial batch is fine).
    outdir : str or Path
        Created if needed; receives ``completeness.png``, ``convergence.png``,
        ``completeness_vs_<name>.png`` per swept setting, ``failures.png``,
        ``report.md`` and ``report.json``.

    Returns
    -------
    dict
        The JSON summary (also written to ``report.json``).

    Raises
    ------
    InputError
        Unreadable file, or no finished field in it.
    """
    batch = load_batch(batch_path)
    s = batch.summary
    if len(s["job"]) == 0:
        raise InputError(f"{batch_path}: no finished field to report on")
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    figures = []

    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    ax.hist(
        100 * s["completeness"],
        bins=min(40, max(5, len(s["job"]) // 4)),
        color="tab:blue",
        edgecolor="white",
    )
    ax.set_xlabel("completeness (% of targets reached)")
    ax.set_ylabel("fields")
    ax.set_title(f"Completeness over {len(s['job'])} fields")
    _save(fig, out / "completeness.png")
    figures.append("completeness.png")

    robot_steps = _robot_convergence_steps(batch_path, s["job"])
    fig = Figure(figsize=(10, 4))
    a1, a2 = fig.subplots(1, 2)
    a1.hist(s["motion_time_s"], bins=30, color="tab:green", edgecolor="white")
    a1.set_xlabel("field motion time (s)")
    a1.set_ylabel("fields")
    a1.set_title("Convergence time per field")
    a2.hist(robot_steps, bins=40, color="tab:olive", edgecolor="white")
    a2.set_xlabel("convergence step of each robot that reached its target")
    a2.set_ylabel("robots")
    a2.set_title("Convergence step per robot")
    _save(fig, out / "convergence.png")
    figures.append("convergence.png")

    sweeps = {}
    for name in batch.sweep_names:
        col = s[f"param_{name}"]
        values = list(dict.fromkeys(col.tolist()))
        try:
            values.sort()
        except TypeError:
            pass
        rows = []
        for v in values:
            c = s["completeness"][col == v]
            rows.append({"value": v, **_stats(c)})
        sweeps[name] = rows
        x = np.arange(len(values))
        mean = np.array([r["mean"] for r in rows]) * 100
        lo = np.array([r["p10"] for r in rows]) * 100
        hi = np.array([r["p90"] for r in rows]) * 100
        fig = Figure(figsize=(6, 4))
        ax = fig.subplots()
        ax.errorbar(x, mean, yerr=[mean - lo, hi - mean], fmt="o-", capsize=4)
        ax.set_xticks(x, [str(v) for v in values])
        ax.set_xlabel(name)
        ax.set_ylabel("completeness (%): mean, 10-90 % range")
        ax.set_title(f"Completeness versus {name}")
        _save(fig, out / f"completeness_vs_{name}.png")
        figures.append(f"completeness_vs_{name}.png")

    failures = batch.failures()
    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    if failures:
        ax.barh(list(failures)[::-1], list(failures.values())[::-1], color="tab:red")
    else:
        ax.text(0.5, 0.5, "no failures", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("robots (summed over fields)")
    ax.set_title("Failure reasons")
    _save(fig, out / "failures.png")
    figures.append("failures.png")

    report = {
        "batch": str(batch_path),
        "fields_finished": int(len(s["job"])),
        "fields_total": int(batch.attrs.get("n_jobs", len(s["job"]))),
        "package_version": str(batch.attrs.get("package_version", "")),
        "completeness": _stats(s["completeness"]),
        "fields_complete": int((s["completeness"] >= 1.0).sum()),
        "steps": _stats(s["steps"]),
        "motion_time_s": _stats(s["motion_time_s"]),
        "robot_convergence_step": _stats(robot_steps),
        "wall_s_per_field": _stats(s["wall_s"]),
        "collisions": int(s["collisions"].sum()),
        "failures": failures,
        "sweeps": sweeps,
        "figures": figures,
    }
    (out / "report.json").write_text(json.dumps(report, indent=2, default=_jsonable) + "\n")
    (out / "report.md").write_text(_markdown(report))
    return report


def _jsonable(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(type(x))


def _fmt(st: dict, scale=1.0, unit="") -> str:
    if not st.get("n"):
        return "n/a"
    return (
        f"mean {st['mean'] * scale:.2f}{unit}, median {st['median'] * scale:.2f}{unit}, "
        f"10-90 % {st['p10'] * scale:.2f}-{st['p90'] * scale:.2f}{unit}"
    )


def _markdown(r: dict) -> str:
    lines = [
        f"# Batch report: {r['batch']}",
        "",
        f"{r['fields_finished']} of {r['fields_total']} fields finished "
        f"(astrobot-mnf {r['package_version']}).",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| completeness | {_fmt(r['completeness'], 100, ' %')} |",
        f"| fields fully complete | {r['fields_complete']} |",
        f"| steps per field | {_fmt(r['steps'])} |",
        f"| motion time per field | {_fmt(r['motion_time_s'], unit=' s')} |",
        f"| robot convergence step | {_fmt(r['robot_convergence_step'])} |",
        f"| wall time per field | {_fmt(r['wall_s_per_field'], unit=' s')} |",
        f"| collisions (FCL-verified) | {r['collisions']} |",
        "",
    ]
    lines += ["## Failure reasons", ""]
    if r["failures"]:
        lines += ["| reason | robots |", "|---|---|"]
        lines += [f"| {k} | {v} |" for k, v in r["failures"].items()]
    else:
        lines.append("None.")
    lines.append("")
    for name, rows in r["sweeps"].items():
        lines += [
            f"## Completeness versus {name}",
            "",
            f"| {name} | fields | mean | median | 10 % | 90 % |",
            "|---|---|---|---|---|---|",
        ]
        lines += [
            f"| {row['value']} | {row['n']} | {100 * row['mean']:.2f} % | "
            f"{100 * row['median']:.2f} % | {100 * row['p10']:.2f} % | "
            f"{100 * row['p90']:.2f} % |"
            for row in rows
        ]
        lines.append("")
    lines += ["## Figures", ""] + [f"![{f[:-4]}]({f})" for f in r["figures"]] + [""]
    return "\n".join(lines)
