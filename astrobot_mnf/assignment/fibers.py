"""The fibers on the beta arm that a catalog target may ask for.

A fiber is an offset ``(u, v)`` (mm) in the beta-arm frame: ``u`` along the arm
from the elbow, ``v`` to its left. Without named fibers in the layout every robot
has one fiber, the default, at ``(beta_len, 0)`` — the tip that
:func:`astrobot_mnf.kinematics.fiber` uses; a layout may name fibers per robot
(``Robot.fibers``, the same frame as :func:`astrobot_mnf.kinematics.fiber_xy`).
The joint angles of a fiber come from
:func:`astrobot_mnf.kinematics.inverse_branches`, the package's one inverse
kinematics.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_FIBER = ""


@dataclass(frozen=True)
class FiberSet:
    """The fibers every robot carries.

    Attributes
    ----------
    names : tuple of str
        Fiber names; ``("",)`` when the layout names none (the default tip).
    offsets : ndarray, shape (F, N, 2)
        ``(u, v)`` offset (mm) of fiber ``f`` on robot ``n`` in its beta-arm frame;
        ``nan`` where robot ``n`` does not carry fiber ``f``.
    science : ndarray of bool, shape (F,)
        Whether fiber ``f`` observes catalog targets (``Layout.science_fibers``);
        all true when not given.
    """

    names: tuple[str, ...]
    offsets: np.ndarray
    science: np.ndarray | None = None

    def __post_init__(self):
        if self.science is None:
            object.__setattr__(self, "science", np.ones(len(self.names), bool))


def layout_fibers(layout) -> FiberSet:
    """The fibers of ``layout``: its named fibers, or the default beta-arm tip.

    Named fibers come from ``Robot.fibers`` (``layout.fiber_names`` and
    ``layout.fiber_offsets``); rows of robots that do not carry a fiber are
    ``nan``. Robots that carry no named fiber keep the default tip, listed as
    fiber ``""``. ``science`` marks the fibers :meth:`Layout.is_science_fiber` accepts.
    """
    arr = layout.arrays
    n = len(arr.ids)
    tip = np.stack([arr.beta_len, np.zeros(n)], axis=1)
    names = tuple(getattr(layout, "fiber_names", ()))
    if not names:
        return FiberSet((DEFAULT_FIBER,), tip[None])
    offs = np.stack([np.asarray(layout.fiber_offsets(name), dtype=float) for name in names])
    bare = np.isnan(offs[..., 0]).all(axis=0)  # robots without any named fiber
    if bare.any():
        names = (DEFAULT_FIBER, *names)
        offs = np.concatenate([np.where(bare[:, None], tip, np.nan)[None], offs])
    return FiberSet(names, offs, np.array([layout.is_science_fiber(f) for f in names], bool))
