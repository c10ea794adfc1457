"""The paper's 6-agent, 4-obstacle figures: trajectories and potentials over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from astrobot_mnf.atomic import save_figure_atomic
from astrobot_mnf.coordination.gradient import coordinate
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.potentials import MNF, Association, MNFParams
from astrobot_mnf.scenes.points import PointScene

#: A fixed 6-agent, 4-obstacle scene in a 12 x 8 area (the paper gives no coordinates).
STARTS = np.array([[1.0, 1.0], [1.0, 4.0], [1.0, 7.0], [11.0, 7.0], [11.0, 4.0], [11.0, 1.0]])
TARGETS = np.array([[10.0, 6.5], [10.0, 2.0], [9.5, 4.2], [2.0, 1.5], [2.5, 6.0], [2.0, 4.0]])
OBSTACLES = np.array([[4.0, 3.0], [6.0, 5.5], [8.0, 2.5], [6.0, 1.2]])


def six_agent_scene() -> tuple[PointScene, np.ndarray]:
    """The figure scene and its start configuration."""
    return PointScene(TARGETS, OBSTACLES, (12.0, 8.0), sc.AGENT_RADIUS, sc.OBSTACLE_RADIUS), STARTS


def make_figures(outdir: str | Path) -> list[Path]:
    """Write trajectory and potential PNGs for total and partial (1,3,5 vs 2,4,6) associations."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    scene, q0 = six_agent_scene()
    params = MNFParams(lambda1=0.4, lambda2=12.0, lambda3=0.001, beta=10.0)
    cases = {
        "total": Association.total(6),
        "partial": Association.coalitions(6, [[0, 2, 4], [1, 3, 5]]),
    }
    written = []
    for name, assoc in cases.items():
        res = coordinate(scene, MNF(params, assoc), sc.coordinator_config("MNF"), q0)
        fig = Figure(figsize=(7, 5))
        ax = fig.subplots()
        for o in OBSTACLES:
            ax.add_patch(Circle(o, sc.OBSTACLE_RADIUS, color="0.4"))
        for i in range(6):
            ax.plot(res.paths[:, i, 0], res.paths[:, i, 1], label=f"agent {i + 1}")
            ax.plot(*q0[i], "o", color=ax.lines[-1].get_color())
            ax.plot(*TARGETS[i], "x", color=ax.lines[-1].get_color())
        ax.set_aspect("equal")
        ax.set_xlim(0, 12)
        ax.set_ylim(0, 8)
        ax.set_title(f"MNF trajectories, {name} association")
        ax.legend(fontsize=7, loc="upper center", ncol=3)
        p = out / f"trajectories_{name}.png"
        save_figure_atomic(fig, p, dpi=120)
        written.append(p)
        fig = Figure(figsize=(7, 4))
        ax = fig.subplots()
        for i in range(6):
            ax.plot(np.arange(res.steps + 1) * res.dt, res.potentials[:, i], label=f"agent {i + 1}")
        ax.set_yscale("symlog")
        ax.set_xlabel("time (steps)")
        ax.set_ylabel("phi_i")
        ax.set_title(f"MNF potentials, {name} association")
        ax.legend(fontsize=7)
        p = out / f"potentials_{name}.png"
        save_figure_atomic(fig, p, dpi=120)
        written.append(p)
    return written
