"""Associations: which agents feed each other's associative term.

An association is an (N,) integer array of coalition labels. Agent i's
associative sum is the sum of |e_k|^2 over the other members k of its coalition,
computed for all agents at once with ``np.bincount``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from astrobot_mnf.errors import InputError


@dataclass(frozen=True)
class Association:
    """Coalition labels of N agents.

    Attributes
    ----------
    labels : ndarray, shape (N,)
        Coalition label of each agent, ``0 .. K-1``.
    kind : str
        ``"total"``, ``"partial"`` or ``"none"`` (for reports).
    """

    labels: np.ndarray
    kind: str = "partial"

    @classmethod
    def total(cls, n: int) -> Association:
        """Every agent in one coalition."""
        return cls(np.zeros(_count(n), dtype=np.intp), "total")

    @classmethod
    def none(cls, n: int) -> Association:
        """No association: every agent alone (the associative term vanishes)."""
        return cls(np.arange(_count(n), dtype=np.intp), "none")

    @classmethod
    def coalitions(cls, n: int, groups) -> Association:
        """Explicit coalitions as lists of agent ids; unlisted agents are alone.

        Raises
        ------
        InputError
            If an id is out of range or listed twice.
        """
        n = _count(n)
        labels = np.full(n, -1, dtype=np.intp)
        for c, group in enumerate(groups):
            for a in group:
                if not (isinstance(a, int | np.integer) and 0 <= a < n):
                    raise InputError(f"coalitions: agent id {a!r} is not in 0..{n - 1}")
                if labels[a] >= 0:
                    raise InputError(f"coalitions: agent id {a} is in two coalitions")
                labels[a] = c
        alone = np.flatnonzero(labels < 0)
        labels[alone] = len(groups) + np.arange(alone.size)
        return cls(labels, "partial")

    @classmethod
    def uniform(cls, n: int, k: int) -> Association:
        """Split agents 0..n-1 into ``k`` coalitions of (almost) equal size, round robin."""
        n = _count(n)
        if not (isinstance(k, int | np.integer) and 1 <= k <= n):
            raise InputError(f"coalitions: number of coalitions must be in 1..{n}, got {k!r}")
        return cls(np.arange(n, dtype=np.intp) % int(k), "partial" if k > 1 else "total")

    @property
    def n_coalitions(self) -> int:
        """Number of distinct coalitions."""
        return int(np.unique(self.labels).size)

    def peer_sum(self, values: np.ndarray) -> np.ndarray:
        """For each agent, the sum of ``values`` over the other members of its coalition."""
        total = np.bincount(self.labels, weights=values)
        return total[self.labels] - values


def _count(n) -> int:
    if not (isinstance(n, int | np.integer) and n >= 1):
        raise InputError(f"n_agents: must be a positive integer, got {n!r}")
    return int(n)
