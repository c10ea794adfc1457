"""Validated, frozen parameter sets of the potentials."""

from __future__ import annotations

from dataclasses import dataclass

from astrobot_mnf.errors import InputError
from astrobot_mnf.validation import positive


@dataclass(frozen=True)
class MNFParams:
    """Factors of the confined function and the attraction kernel (paper eq. psi, omega).

    Attributes
    ----------
    lambda1 : float
        Attractive factor (> 0), units 1/length^2 of potential.
    lambda2 : float
        Repulsive factor (> 0).
    lambda3 : float
        Associative factor (>= 0; 0 behaves like no association).
    beta : float
        Kernel factor of omega = beta * |e| (> 0).
    alpha : float or None
        Confinement factor (> 1) used for every agent; ``None`` solves the optimal
        factor alpha-dagger per agent in ``MNF.prepare``.
    d_floor : float
        Clearances below this are treated as this value in the 1/d^2 repulsion, so
        a contact yields a large but finite push instead of inf/nan (> 0).
    """

    lambda1: float = 0.4
    lambda2: float = 12.0
    lambda3: float = 0.001
    beta: float = 10.0
    alpha: float | None = None
    d_floor: float = 1e-3

    def __post_init__(self):
        positive("lambda1", self.lambda1)
        positive("lambda2", self.lambda2)
        positive("lambda3", self.lambda3, strict=False)
        positive("beta", self.beta)
        positive("d_floor", self.d_floor)
        if self.alpha is not None:
            positive("alpha", self.alpha)
            if not self.alpha > 1:
                raise InputError(f"alpha: the confinement factor must be > 1, got {self.alpha!r}")


@dataclass(frozen=True)
class DNFParams:
    """Parameters of the decentralized navigation function baseline.

    Attributes
    ----------
    k : float
        Tuning exponent of phi = gamma / (gamma^k + G)^(1/k) (> 0); larger k
        makes the function closer to a navigation function (fewer spurious minima).
    sensing_radius : float
        Clearance beyond which a neighbour no longer contributes to G (> 0).
    scale : float or None
        Length used to make gamma = |e|^2 / scale^2 dimensionless; ``None`` uses
        the largest extent of the scene's configuration box.
    d_floor : float
        Clearances are floored to this value inside log-terms (> 0).
    """

    k: float = 2.0
    sensing_radius: float = 1.5
    scale: float | None = None
    d_floor: float = 1e-6

    def __post_init__(self):
        positive("k", self.k)
        positive("sensing_radius", self.sensing_radius)
        positive("d_floor", self.d_floor)
        if self.scale is not None:
            positive("scale", self.scale)


@dataclass(frozen=True)
class DecentralizedNFParams:
    """Parameters of the De Gennaro-Jadbabaie decentralized navigation function.

    Attributes
    ----------
    k : float
        Tuning exponent of phi = (gamma + f) / ((gamma + f)^k + G)^(1/k) (> 0).
    sensing_radius : float
        Clearance beyond which a neighbour or a wall no longer contributes to G (> 0).
    f_height : float
        Y, the value of f at G = 0 (> 0): it keeps phi = 1 on a contact even at the target.
    f_width : float
        X, the G below which f is active (> 0); f and f' vanish at G = X.
    scale : float or None
        Length that makes gamma = |e|^2 / scale^2 dimensionless; ``None`` uses the
        largest extent of the scene's configuration box.
    walls : bool
        Whether the four walls of the configuration box count as obstacles in G.
    d_floor : float
        Clearances are floored to this value inside log-terms (> 0).
    """

    k: float = 16.0
    sensing_radius: float = 0.5
    f_height: float = 0.1
    f_width: float = 0.1
    scale: float | None = None
    walls: bool = True
    d_floor: float = 1e-6

    def __post_init__(self):
        positive("k", self.k)
        positive("sensing_radius", self.sensing_radius)
        positive("f_height", self.f_height)
        positive("f_width", self.f_width)
        positive("d_floor", self.d_floor)
        if self.scale is not None:
            positive("scale", self.scale)
