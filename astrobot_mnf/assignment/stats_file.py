"""Assignment statistics over many catalogs: one HDF5 table (h5py) and its figure.

A small writer of its own (the batch HDF5 engine is being refactored): the file
holds one group ``runs`` with one dataset per column (numbers as float64 or
int64, text as UTF-8 strings), all of the same length, and the run's metadata as
attributes of the root (``format``, ``version``, ``command``, ``layout``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

FORMAT = "astrobot-mnf-assignment-stats"
VERSION = 1


def write_stats(path: str | Path, records: list[dict], meta: dict) -> None:
    """Write ``records`` (dicts with the same scalar keys) as columns under ``/runs``.

    Values that are dicts or lists are stored as JSON text.
    """
    import h5py

    keys = list(records[0]) if records else []
    with h5py.File(path, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["version"] = VERSION
        for k, v in meta.items():
            f.attrs[k] = v if isinstance(v, int | float | str) else json.dumps(v)
        g = f.create_group("runs")
        for key in keys:
            col = [r[key] for r in records]
            if all(isinstance(v, bool | np.bool_) for v in col):
                g.create_dataset(key, data=np.array(col, dtype=bool))
            elif all(isinstance(v, int | np.integer) and not isinstance(v, bool) for v in col):
                g.create_dataset(key, data=np.array(col, dtype=np.int64))
            elif all(isinstance(v, int | float | np.number) or v is None for v in col):
                data = np.array([np.nan if v is None else v for v in col], dtype=float)
                g.create_dataset(key, data=data)
            else:
                text = [v if isinstance(v, str) else json.dumps(v) for v in col]
                g.create_dataset(key, data=np.array(text, dtype=object), dtype=h5py.string_dtype())


def read_stats(path: str | Path) -> tuple[list[dict], dict]:
    """Records and metadata written by :func:`write_stats`."""
    import h5py

    with h5py.File(path, "r") as f:
        meta = dict(f.attrs)
        cols = {}
        for key, ds in f["runs"].items():
            data = ds[()]
            if ds.dtype.kind == "O":
                data = [v.decode() if isinstance(v, bytes) else v for v in data]
            cols[key] = list(data)
    n = len(next(iter(cols.values()))) if cols else 0
    return [{k: cols[k][i] for k in cols} for i in range(n)], meta


def density_figure(records: list[dict], path_png: str | Path | None = None):
    """Assigned fraction of robots and greedy/ILP weight ratio vs catalog density.

    ``records`` need ``density``, ``method``, ``seed``, ``assigned_fraction`` and
    ``weight``. Built on :class:`matplotlib.figure.Figure` (no pyplot state).
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.2), dpi=110)
    ax1, ax2 = fig.subplots(1, 2)
    dens = sorted({r["density"] for r in records})
    for method, style in (("ilp", "o-"), ("greedy", "s--")):
        mean = [_stat(records, d, method, "assigned_fraction", np.mean) for d in dens]
        std = [_stat(records, d, method, "assigned_fraction", np.std) for d in dens]
        ax1.errorbar(dens, mean, yerr=std, fmt=style, capsize=3, label=method)
    ax1.set_xscale("log")
    ax1.set_xlabel("catalog size / robots")
    ax1.set_ylabel("robots with a target")
    ax1.set_ylim(0, 1.02)
    ax1.legend()
    ax1.grid(alpha=0.3)
    ratio = []
    for d in dens:
        pairs = _paired(records, d)
        ratio.append([g / i for i, g in pairs if i > 0])
    ax2.boxplot(ratio, positions=range(len(dens)), widths=0.5)
    ax2.set_xticks(range(len(dens)), [f"{d:.2g}" for d in dens])
    ax2.set_xlabel("catalog size / robots")
    ax2.set_ylabel("greedy weight / ILP weight")
    ax2.axhline(1.0, color="0.5", lw=0.8)
    ax2.grid(alpha=0.3)
    fig.suptitle("Target assignment: ILP vs greedy")
    fig.tight_layout()
    if path_png:
        fig.savefig(path_png)
    return fig


def _stat(records, density, method, key, fn):
    vals = [r[key] for r in records if r["density"] == density and r["method"] == method]
    return float(fn(vals)) if vals else np.nan


def _paired(records, density):
    by = {}
    for r in records:
        if r["density"] == density:
            by.setdefault(r["seed"], {})[r["method"]] = r["weight"]
    return [(v["ilp"], v["greedy"]) for v in by.values() if "ilp" in v and "greedy" in v]
