"""Seeded random scenarios with the paper's agent/obstacle counts and areas.

Units: lengths in the paper's area units (the areas are 30 x 15 and 40 x 25);
time in coordinator steps (dt = 1). Agents are discs of radius 0.2, obstacles
discs of radius 0.4 (the paper does not give sizes; these keep the densest
scenario, 150 objects in 40 x 25, well away from jamming). Starts, targets and
obstacles are sampled uniformly with a minimum centre separation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from astrobot_mnf import seeds
from astrobot_mnf.coordination.gradient import CoordinatorConfig
from astrobot_mnf.errors import InputError
from astrobot_mnf.paper.flow import FlowConfig
from astrobot_mnf.potentials import DNFParams, MNFParams
from astrobot_mnf.potentials.params import DecentralizedNFParams
from astrobot_mnf.scenes.points import PointScene

AGENT_RADIUS = 0.2
OBSTACLE_RADIUS = 0.4
MIN_SEPARATION = 1.5
MARGIN = 0.5


@dataclass(frozen=True)
class Setup:
    """One column of a paper table."""

    agents: int
    obstacles: int
    area: tuple[float, float]
    lambda2: float
    lambda3: float
    coalitions: int = 1


#: Table 1 (total associations): counts, areas and potential setups of the paper.
TABLE1 = (
    Setup(20, 12, (30.0, 15.0), 12.0, 0.001),
    Setup(30, 21, (30.0, 15.0), 13.0, 0.0005),
    Setup(80, 40, (40.0, 25.0), 14.0, 0.0002),
    Setup(100, 50, (40.0, 25.0), 15.0, 0.0001),
)
#: Table 1's published results (kappa, alpha-dagger).
TABLE1_PAPER = ((0.734, 5.396), (0.681, 7.410), (0.593, 8.198), (0.502, 7.364))

#: Table 2 (partial associations): 100 agents, 50 obstacles, 40 x 25, K coalitions.
TABLE2 = (
    Setup(100, 50, (40.0, 25.0), 12.0, 0.001, 5),
    Setup(100, 50, (40.0, 25.0), 13.0, 0.0005, 10),
    Setup(100, 50, (40.0, 25.0), 14.0, 0.0002, 20),
    Setup(100, 50, (40.0, 25.0), 15.0, 0.0001, 50),
)
TABLE2_PAPER = (0.522, 0.47, 0.602, 0.689)
#: Table 2's control: the same coalition counts with lambda2 and lambda3 held at
#: Table 2's first column, so only the coalitions change.
TABLE2_CONTROL = tuple(Setup(100, 50, (40.0, 25.0), 12.0, 0.001, s.coalitions) for s in TABLE2)

BETA = 10.0
LAMBDA1 = 0.4


def sample_points(
    rng: np.random.Generator,
    count: int,
    area,
    existing: np.ndarray,
    min_sep: float = MIN_SEPARATION,
) -> np.ndarray:
    """``count`` points in the area at least ``min_sep`` from each other and ``existing``."""
    pts = list(existing)
    out = []
    lo = np.array([MARGIN, MARGIN])
    hi = np.array(area, dtype=float) - MARGIN
    tries = 0
    while len(out) < count:
        tries += 1
        if tries > 200000:
            raise RuntimeError("could not place points; the scenario is too dense")
        p = rng.uniform(lo, hi)
        if pts and np.min(np.linalg.norm(np.asarray(pts) - p, axis=1)) < min_sep:
            continue
        pts.append(p)
        out.append(p)
    return np.array(out).reshape(-1, 2)


def make_scenario(
    setup: Setup,
    seed: int,
    agent_radius: float = AGENT_RADIUS,
    obstacle_radius: float = OBSTACLE_RADIUS,
) -> tuple[PointScene, np.ndarray]:
    """Scene and start configuration for one seeded random scenario.

    Other radii (the sensitivity study) keep the same centres: the draw does not
    depend on them.
    """
    rng = seeds.generator(seed)
    obstacles = sample_points(rng, setup.obstacles, setup.area, np.zeros((0, 2)))
    targets = sample_points(rng, setup.agents, setup.area, obstacles)
    starts = sample_points(rng, setup.agents, setup.area, obstacles, min_sep=MIN_SEPARATION)
    # Starts only need to avoid obstacles and each other; re-sample those on a target.
    scene = PointScene(targets, obstacles, setup.area, agent_radius, obstacle_radius)
    return scene, starts


def table1_scene_seed(column: int, seed: int) -> int:
    """The scene seed of Table 1 column ``column``'s scenario ``seed``: ``1000 (column + 1)
    + seed``, the same scenario in the tables, the sweep, the sensitivity study and the
    figures (the tuning scenes, ``900 + seed``, are disjoint from it)."""
    return 1000 * (int(column) + 1) + int(seed)


def mnf_params(setup: Setup) -> MNFParams:
    """The paper's potential setup for one column (alpha left to ``experiment.confined_mnf``)."""
    return MNFParams(lambda1=LAMBDA1, lambda2=setup.lambda2, lambda3=setup.lambda3, beta=BETA)


def dnf_params() -> DNFParams:
    """Parameters of the older Tanner-Kumar-style DNF (kept for the astrobot pipeline tests)."""
    return DNFParams(k=2.0, sensing_radius=1.5)


#: The DNF baseline of the tables (De Gennaro-Jadbabaie form), chosen by ``paper tune``
#: (the same 9-candidate budget as the MNF's alpha, seeds 900-902; was k 32, sensing
#: radius 0.5 from an earlier DNF-only search); see docs/paper-reproduction.md.
DNF_BASELINE = DecentralizedNFParams(k=32.0, sensing_radius=0.25, f_height=0.1, f_width=0.1)

#: Both methods treat the four walls of the area as obstacles, as the paper does
#: ("the boundary of their configuration space [is] considered as obstacles. We
#: similarly take the same assumption into account for MNFs"): the DNF through its
#: wall bumps (``DecentralizedNFParams.walls``), the MNF through one 1/d^2 term per
#: wall in psi and in the alpha-dagger search (``MNF(walls=True)``). Before issue 27
#: only the DNF had them.
MNF_WALLS = True

#: The tables' MNF confinement factor, chosen by ``paper tune`` (both methods' 9
#: candidates on tuning seeds 900-902, docs/paper-reproduction.md "Fair baselines"):
#: a number gives every agent that alpha; "solved" the per-agent solve (S_i = 0, up to
#: :data:`ALPHA_SEARCH_MAX`), the tables' MNF before issue 27.
MNF_ALPHA: float | str = 1024.0
ALPHA_SEARCH_MAX = 1024.0

#: Time conventions: "normalized" is Algorithm 1 with every step clipped to the same
#: length (constant speed); "gradient" is the pure gradient flow dq/dt = -grad phi with
#: one shared gain, integrated by :mod:`astrobot_mnf.paper.flow`.
CONVENTIONS = ("normalized", "gradient")
#: The shared gain of the normalized convention: large enough that every step of
#: both methods is clipped to ``MAX_STEP`` until arrival (direction only).
NORMALIZED_GAIN = 1e6
MAX_STEP = 0.05
TOLERANCE = 0.05
#: Every step of both methods, in both conventions, is also limited to this fraction
#: of the agent's nearest clearance (``CoordinatorConfig.clearance_fraction``,
#: ``FlowConfig.clearance_fraction``): below 1/2 no discrete step can reach contact,
#: as the continuous flow cannot. It replaced a cap on alpha by a contact check
#: (stopping clearance 0.1), which held alpha near 92 where S_i(0) is large and
#: left 1-8 % of agents in unconfined minima; see docs/paper-reproduction.md.
CLEARANCE_FRACTION = 0.4
#: Stopping clearance of the contact check that caps alpha (None: no cap below
#: ``alpha_max``; the clearance-limited steps keep the runs contact-free).
CONTACT_CLEARANCE = None
#: Grid spacing of the critical-point search (the narrowest passage between two
#: objects in an agent's configuration space is 1.5 - 2 * 0.6 = 0.3, six cells).
CP_SPACING = 0.05


def coordinator_config(
    method: str, convention: str = "normalized", max_steps: int = 4000
) -> CoordinatorConfig:
    """Algorithm 1's settings, the same for both methods.

    One gain for both methods (:data:`NORMALIZED_GAIN`), so every step has the
    length ``MAX_STEP`` per dimension until arrival: a constant-speed planner in
    which only the direction of the gradient matters. ``method`` is accepted for
    the callers that name it; it changes nothing. The deadlock window is long
    (500 steps, 25 length units of motion) so that an agent on a long detour is not
    stopped as deadlocked.
    """
    if convention != "normalized":
        raise InputError(f"convention: Algorithm 1 runs 'normalized', got {convention!r}")
    return CoordinatorConfig(
        gamma=NORMALIZED_GAIN,
        max_step=MAX_STEP,
        dt=1.0,
        max_steps=max_steps,
        tolerance=TOLERANCE,
        deadlock_window=500,
        deadlock_threshold=1e-3,
        clearance_fraction=CLEARANCE_FRACTION,
    )


def flow_config(max_steps: int = 20000) -> FlowConfig:
    """The pure gradient flow's settings (gain 1 for both methods)."""
    return FlowConfig(
        gain=1.0,
        s_max=MAX_STEP,
        max_steps=max_steps,
        tolerance=TOLERANCE,
        deadlock_window=500,
        deadlock_threshold=1e-3,
        clearance_fraction=CLEARANCE_FRACTION,
    )
