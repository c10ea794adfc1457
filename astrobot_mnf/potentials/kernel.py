"""The attraction kernel omega = beta |q - q^t| used inside the confinement region."""

from __future__ import annotations

import numpy as np


def omega_value(e: np.ndarray, beta: float) -> np.ndarray:
    """Kernel value beta*|e| for errors ``e`` of shape (..., 2)."""
    return beta * np.linalg.norm(e, axis=-1)


def omega_gradient(e: np.ndarray, beta: float) -> np.ndarray:
    """Kernel gradient beta*e/|e|, shape (..., 2); 0 at the target (a subgradient)."""
    n = np.linalg.norm(e, axis=-1, keepdims=True)
    return np.divide(beta * e, n, out=np.zeros_like(e, dtype=float), where=n > 0)
