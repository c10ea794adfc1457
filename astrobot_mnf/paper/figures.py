"""The paper's figures, made by the tables' own code path.

The 6-agent, 4-obstacle scene (the paper gives no coordinates; ours are fixed
below) with both methods' trajectories and potentials over time, for total and
partial (1,3,5 vs 2,4,6) associations, and one dense Table 1 scene (100/50, seed 0)
with each method's failed agents marked. Every run is the tables': their MNF
(:func:`astrobot_mnf.paper.experiment.confined_mnf`: the tuned alpha, the walls),
their DNF (``scenarios.DNF_BASELINE``) and Algorithm 1 under the normalized
convention with the clearance-limited steps (``scenarios.coordinator_config``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from astrobot_mnf.atomic import save_figure_atomic
from astrobot_mnf.coordination.gradient import coordinate
from astrobot_mnf.paper import experiment as ex
from astrobot_mnf.paper import scenarios as sc
from astrobot_mnf.potentials import Association
from astrobot_mnf.potentials.dnf import DecentralizedNF
from astrobot_mnf.scenes.points import PointScene
from astrobot_mnf.viz.draw import FAILED

#: A fixed 6-agent, 4-obstacle scene in a 12 x 8 area (the paper gives no coordinates).
STARTS = np.array([[1.0, 1.0], [1.0, 4.0], [1.0, 7.0], [11.0, 7.0], [11.0, 4.0], [11.0, 1.0]])
TARGETS = np.array([[10.0, 6.5], [10.0, 2.0], [9.5, 4.2], [2.0, 1.5], [2.5, 6.0], [2.0, 4.0]])
OBSTACLES = np.array([[4.0, 3.0], [6.0, 5.5], [8.0, 2.5], [6.0, 1.2]])
#: The 6-agent scene's potential setup: Table 1's first column's factors.
SIX = sc.Setup(6, 4, (12.0, 8.0), 12.0, 0.001)
#: The dense scene: Table 1's 100/50 column, seed 0 (scene seed 4000).
DENSE_COLUMN, DENSE_SEED = 3, 0
#: Agents' colours: matplotlib's cycle without its red, which marks failed agents only.
COLOURS = [f"C{k}" for k in range(10) if k != 3]
#: The files :func:`make_figures` writes (the dense scene's last).
NAMES = (
    "trajectories_total.png", "potentials_total.png", "trajectories_partial.png",
    "potentials_partial.png", "dense_failures.png",
)  # fmt: skip


def six_agent_scene() -> tuple[PointScene, np.ndarray]:
    """The figure scene and its start configuration."""
    return PointScene(TARGETS, OBSTACLES, (12.0, 8.0), sc.AGENT_RADIUS, sc.OBSTACLE_RADIUS), STARTS


def _runs(scene, q0, setup, association=None) -> dict:
    """Both methods' Algorithm 1 runs as the tables make them (potentials recorded)."""
    mnf = ex.confined_mnf(setup, coalitions=association)
    cfg = sc.coordinator_config("MNF")
    return {
        "MNF": coordinate(scene, mnf, cfg, q0),
        "DNF": coordinate(scene, DecentralizedNF(sc.DNF_BASELINE), cfg, q0),
    }


def _scene_panel(ax, scene, q0, run, title: str, lw: float = 1.0, legend: bool = True) -> None:
    """Obstacles, each agent's path (start o, target x), failed agents in the failure colour."""
    for o, r in zip(scene.obstacles, scene.obstacle_radius, strict=True):
        ax.add_patch(Circle(o, r, color="0.45"))
    reached = np.asarray(run.reached, dtype=bool)
    for i in range(scene.n_agents):
        colour = COLOURS[i % len(COLOURS)] if reached[i] else FAILED
        (line,) = ax.plot(run.paths[:, i, 0], run.paths[:, i, 1], lw=lw, color=colour,
                          label=f"agent {i + 1}" if legend else None)  # fmt: skip
        ax.plot(*q0[i], "o", ms=3, color=line.get_color())
        ax.plot(*scene.targets[i], "x", ms=4, color=line.get_color())
        if not reached[i]:
            ax.plot(*run.paths[-1, i], "s", ms=6, mfc="none", color=FAILED)
    width, height = scene.area
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_aspect("equal")
    ax.set_title(f"{title}: {int(reached.sum())}/{reached.size} home, {run.steps} steps",
                 fontsize=9)  # fmt: skip


def _six_agent_figures(out: Path) -> list[Path]:
    scene, q0 = six_agent_scene()
    cases = {"total": None, "partial": Association.coalitions(6, [[0, 2, 4], [1, 3, 5]])}
    written = []
    for name, assoc in cases.items():
        runs = _runs(scene, q0, SIX, assoc)
        fig = Figure(figsize=(12, 4.5))
        for ax, (method, run) in zip(fig.subplots(1, 2), runs.items(), strict=True):
            _scene_panel(ax, scene, q0, run, f"{method}, {name} association")
        fig.axes[0].legend(fontsize=7, loc="upper center", ncol=3)
        written.append(out / f"trajectories_{name}.png")
        save_figure_atomic(fig, written[-1], dpi=110)
        fig = Figure(figsize=(12, 3.8))
        for ax, (method, run) in zip(fig.subplots(1, 2), runs.items(), strict=True):
            for i in range(6):
                ax.plot(np.arange(run.steps + 1) * run.dt, run.potentials[:, i],
                        color=COLOURS[i], label=f"agent {i + 1}")  # fmt: skip
            ax.set_yscale("symlog", linthresh=1e-3)
            ax.set_xlabel("time (steps)")
            ax.set_ylabel("phi_i")
            ax.set_title(f"{method} potentials, {name} association", fontsize=9)
        fig.axes[0].legend(fontsize=7)
        written.append(out / f"potentials_{name}.png")
        save_figure_atomic(fig, written[-1], dpi=110)
    return written


def make_figures(outdir: str | Path, dense: bool = True) -> list[Path]:
    """Write the figures into ``outdir``; ``dense=False`` skips the dense scene (slow)."""
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    written = _six_agent_figures(out)
    if dense:
        setup = sc.TABLE1[DENSE_COLUMN]
        scene, q0 = sc.make_scenario(setup, sc.table1_scene_seed(DENSE_COLUMN, DENSE_SEED))
        fig = Figure(figsize=(14, 5))
        for ax, (method, run) in zip(fig.subplots(1, 2), _runs(scene, q0, setup).items(),
                                     strict=True):  # fmt: skip
            _scene_panel(ax, scene, q0, run, f"{method}, Table 1 100/50 seed 0", 0.6, False)
        fig.suptitle("failed agents: red paths, final position boxed", fontsize=9)
        written.append(out / "dense_failures.png")
        save_figure_atomic(fig, written[-1], dpi=90)
    return written
