"""The MNF with alpha-dagger solved for the attraction an agent faces when it can get stuck.

The library's :class:`~astrobot_mnf.potentials.MNF` solves alpha-dagger with the
associative sum S_i frozen at its start value. Agents get stuck late, after their
peers have arrived and S_i has shrunk to almost nothing, so the attraction the
confinement must beat is ``l1`` alone, not ``l1 + l3 S_i(0)`` (about 8x larger in
Table 1). :class:`ConfinedMNF` offers three ways to choose that S_i:

``"zero"``
    one alpha per agent, solved with S_i = 0 (the weakest attraction, so the
    largest alpha; conservative for every S_i >= 0);
``"resolved"``
    alpha solved at a ladder of S levels ``S_i(0) * (1, 1/4, 1/16, 1/64, 0)``; at
    every step each agent uses the alpha of the largest level <= its current
    S_i(t) (conservative between levels). S_i does not depend on q_i, so the
    gradient w.r.t. q_i is unchanged;
``"start"``
    S_i(0), the library's behaviour (kept to measure the difference).

The critical-point search runs on one shared fine grid of the scene
(:class:`~astrobot_mnf.potentials.scene_grid.SceneGrid`) and goes up to
``alpha_max`` (1024). A contact check
(:func:`~astrobot_mnf.potentials.confinement.contact_cap`) can cap each agent's
search range when a stopping ``clearance`` is given; the paper tables give none
(``scenarios.CONTACT_CLEARANCE = None``): their steps are clearance-limited instead.
The tables' MNF treats the area's walls as obstacles (``walls=True``,
``scenarios.MNF_WALLS``), as their DNF does.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from astrobot_mnf import numerics as nm
from astrobot_mnf.errors import InputError
from astrobot_mnf.potentials import MNF
from astrobot_mnf.potentials.confinement import (
    ALPHA_MIN,
    agent_field,
    contact_cap,
    solve_alpha_dagger,
)
from astrobot_mnf.potentials.scene_grid import GridCriticalPointFinder, SceneGrid

PEER_MODES = ("zero", "resolved", "start")
#: Fractions of S_i(0) at which the "resolved" mode solves alpha-dagger.
LEVELS = (1.0, 1.0 / 4, 1.0 / 16, 1.0 / 64, 0.0)


class ConfinedMNF(MNF):
    """MNF whose alpha-dagger is solved on a fine scene grid for a chosen S_i.

    Parameters
    ----------
    params : MNFParams
        ``params.alpha`` must be None (alpha is solved here).
    association : Association, optional
    peer_mode : {"zero", "resolved", "start"}
        Which associative sum the confinement is solved for (module docstring).
    spacing : float
        Grid spacing of the critical-point search.
    clearance : float or None
        Stopping clearance of the contact check that caps alpha per agent; None
        searches up to ``alpha_max`` (for runs whose steps are clearance-limited).
    alpha_max : float
        Hard cap of the search.
    alpha_min : float
        Lower end of the search. ``alpha_min == alpha_max`` gives every agent that
        alpha, with its confinement still checked (``report()["verified"]``): the
        tables' tuned fixed alpha.
    walls : bool
        The box walls are obstacles of psi and of the search (``MNF(walls=True)``).
    solution : ConfinedMNF, optional
        A solved ``"zero"``-mode MNF of the same scene, start and (lambda1, lambda2,
        d_floor): its alpha table is reused (with S_i = 0, alpha-dagger depends on
        neither the association nor lambda3, so Table 2's columns share it).

    Attributes
    ----------
    table : ndarray, shape (N, L)
        alpha of each agent at each S level (``levels``).
    levels : ndarray, shape (N, L)
        The S levels, descending per agent.
    solves : list of list of AlphaDagger
        Solver outcome per agent and level.
    """

    def __init__(
        self,
        params,
        association=None,
        peer_mode: str = "zero",
        spacing: float = 0.05,
        clearance: float | None = 0.15,
        alpha_max: float = 1024.0,
        solution: ConfinedMNF | None = None,
        walls: bool = False,
        alpha_min: float = ALPHA_MIN,
    ):
        if peer_mode not in PEER_MODES:
            raise InputError(f"peer_mode: expected one of {PEER_MODES}, got {peer_mode!r}")
        if params.alpha is not None:
            raise InputError("alpha: ConfinedMNF solves alpha; pass MNFParams(alpha=None)")
        super().__init__(params, association, walls=walls)
        self.peer_mode = peer_mode
        self.spacing = float(spacing)
        self.clearance = None if clearance is None else float(clearance)
        self.alpha_cap = float(alpha_max)
        self.alpha_floor = float(alpha_min)
        if not 1.0 < self.alpha_floor <= self.alpha_cap:
            raise InputError(f"alpha_min: expected 1 < alpha_min <= alpha_max, got {alpha_min!r}")
        if solution is not None:
            same = all(
                getattr(solution.params, k) == getattr(params, k)
                for k in ("lambda1", "lambda2", "d_floor")
            )
            same = same and solution.walls == self.walls
            same = same and (solution.alpha_floor, solution.alpha_cap) == (
                self.alpha_floor,
                self.alpha_cap,
            )
            if not (same and peer_mode == solution.peer_mode == "zero"):
                raise InputError("solution: only a 'zero'-mode solve with equal lambda1/2 reuses")
        self.solution = solution

    def prepare(self, scene, q0) -> None:
        """Radius, association and the alpha table for ``scene`` started at ``q0``."""
        key = (id(scene), np.asarray(q0, dtype=float).tobytes())
        if getattr(self, "_solved_for", None) == key:
            return
        # The base class does the checks and the radius; give it a dummy alpha so it
        # skips its own (start-value, coarse-grid) solve.
        wanted = self.params
        self.params = replace(wanted, alpha=2.0)
        try:
            super().prepare(scene, q0)
        finally:
            self.params = wanted
        self._solved_for = key
        q0 = np.asarray(q0, dtype=float)
        if self.solution is not None and self.solution._solved_for == key:
            self.levels, self.solves = self.solution.levels, self.solution.solves
            self.table = self.solution.table
            self.alpha = self.table[:, 0].copy()
            return
        e0 = q0 - self.targets
        peer0 = self.association.peer_sum(np.einsum("ij,ij->i", e0, e0))
        fractions = {"zero": (0.0,), "start": (1.0,), "resolved": LEVELS}[self.peer_mode]
        self.levels = peer0[:, None] * np.asarray(fractions)[None, :]
        grid = SceneGrid(scene, self.spacing, self.params.d_floor, walls=self.walls)
        coarse = grid.subsampled(2)
        self.solves = [
            self._solve_agent(scene, q0, (grid, coarse), i, peer0[i]) for i in range(len(q0))
        ]
        self.table = np.array([[s.alpha for s in row] for row in self.solves])
        self.alpha = self.table[:, 0].copy()

    def _solve_agent(self, scene, q0, grids, i, peer0):
        """alpha-dagger of agent i at each of its S levels (once per run, not per step).

        The search runs on every other grid point first and is finished and checked
        on the full grid (``solve_alpha_dagger(coarse=...)``).
        """
        grid, coarse_grid = grids
        err = float(nm.norm(q0[i] - self.targets[i])) + 2.0
        row = []
        for k, level in enumerate(self.levels[i]):
            # Worst attraction while this level is in use: the next level up (S_i(0) on top).
            s_max = peer0 if k == 0 else self.levels[i][k - 1]
            if self.peer_mode == "zero":
                s_max = peer0
            cap = (
                self.alpha_cap
                if self.clearance is None
                else contact_cap(self.params, err, s_max, self.clearance, self.alpha_cap)
            )
            field = agent_field(scene, i, q0, float(level), self.params, walls=self.walls)
            finder = GridCriticalPointFinder(field, grid)
            coarse = GridCriticalPointFinder(field, coarse_grid)
            row.append(
                solve_alpha_dagger(
                    finder,
                    float(self.radius[i]),
                    alpha_min=min(self.alpha_floor, cap),
                    alpha_max=cap,
                    coarse=coarse,
                )
            )
        return row

    def _update_alpha(self, q) -> None:
        if self.table.shape[1] == 1:
            return
        e = np.asarray(q, dtype=float) - self.targets
        peer = self.association.peer_sum(np.einsum("ij,ij->i", e, e))
        idx = np.count_nonzero(self.levels > peer[:, None], axis=1)
        idx = np.minimum(idx, self.table.shape[1] - 1)
        self.alpha = self.table[np.arange(len(idx)), idx]

    def value(self, q, dist):
        """phi_i for every agent, with each agent's alpha for its current S_i."""
        self._update_alpha(q)
        return super().value(q, dist)

    def gradient(self, q, dist):
        """Gradient of phi_i w.r.t. q_i, with each agent's alpha for its current S_i."""
        self._update_alpha(q)
        return super().gradient(q, dist)

    def report(self) -> dict:
        """alpha-dagger distribution and verified fraction of the S level used at the end."""
        last = [row[-1] for row in self.solves]
        a = np.array([s.alpha for s in last])
        return {
            "peer_mode": self.peer_mode,
            "alpha_median": float(np.median(a)),
            "alpha_mean": float(np.mean(a)),
            "alpha_p90": float(np.percentile(a, 90)),
            "alpha_max": float(np.max(a)),
            "alpha_min": float(np.min(a)),
            "verified": float(np.mean([s.verified for s in last])),
            "capped": float(np.mean([s.alpha >= s.cap for s in last])),
            "cap_median": float(np.median([s.cap for s in last])),
        }
