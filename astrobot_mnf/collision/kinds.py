"""The kinds of pairs the collision engine measures, in one table.

A robot meets three kinds of things: another robot (``robot-robot`` pairs,
``CollisionModel.rr_pairs``), a fixed obstacle capsule (``robot-obstacle``,
``rf_pairs``; every static shape is capsules, :mod:`astrobot_mnf.layout.obstacles`) and
the field boundary (one row per robot, when the layout has a ``field_radius``). The
boundary is its own kind because robots must stay *inside* it: the complement of a
disc is not a capsule.

Code that walks over collisions -- verification, start and target checks, the masks of
:mod:`~astrobot_mnf.collision.pairs` -- reads :data:`PAIR_KINDS` (or :func:`kinds_of`) for
each kind's rows, robots, clearances and the name of what a robot met, instead of naming
the three kinds itself.

A fourth kind of violation is no pair: a robot entering one of its own forbidden joint
regions (:data:`JOINT_REGION`, :mod:`astrobot_mnf.layout.regions`), decided in joint
space without a clearance in mm; verification and the target checks report it by that
name.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from astrobot_mnf.collision.clearance import Clearances
from astrobot_mnf.collision.model import CollisionModel


@dataclass(frozen=True)
class PairKind:
    """One kind of pair.

    Attributes
    ----------
    name : str
        Its name in files and reports (``"robot-robot"``, ...).
    field : str
        The :class:`~astrobot_mnf.collision.clearance.Clearances` attribute holding its
        clearances (``"rr"``, ``"rf"``, ``"boundary"``).
    meets : str
        What the robot of a row meets, for messages: ``"robot"``, ``"obstacle"``,
        ``"boundary"``.
    """

    name: str
    field: str
    meets: str

    def robots(self, model: CollisionModel) -> tuple[np.ndarray, np.ndarray | None]:
        """Robot indices of every row: ``(i, j)`` for robot pairs, ``(i, None)`` else."""
        if self.field == "rr":
            return model.rr_pairs[:, 0], model.rr_pairs[:, 1]
        if self.field == "rf":
            return model.rf_pairs[:, 0], None
        return np.arange(model.n_robots), None

    def values(self, c: Clearances) -> np.ndarray | None:
        """Its clearances in ``c`` (``None`` for the boundary of a layout without one)."""
        return getattr(c, self.field)

    def other(self, model: CollisionModel, row: int) -> tuple[str, int | None]:
        """What the robot of ``row`` meets: ``("robot", id)``, ``(obstacle kind, id)``
        (``"fiducial"``, ``"gfa"``, ...) or ``("boundary", None)``."""
        if self.field == "rr":
            return "robot", int(model.arrays.ids[model.rr_pairs[row, 1]])
        if self.field == "rf":
            o = model.obstacle_of(model.rf_pairs[row, 1])
            return o.kind, int(o.id)
        return "boundary", None


RR = PairKind("robot-robot", "rr", "robot")
RF = PairKind("robot-obstacle", "rf", "obstacle")
BD = PairKind("boundary", "boundary", "boundary")
#: Every pair kind, in the order clearances and reports list them.
PAIR_KINDS = (RR, RF, BD)
#: The name of a robot inside one of its forbidden joint regions (not a pair kind).
JOINT_REGION = "joint-region"


def kinds_of(model: CollisionModel, boundary: bool = True) -> tuple[PairKind, ...]:
    """The kinds a model has: the boundary only with a ``field_radius`` (and ``boundary``)."""
    with_bd = boundary and model.field_radius is not None
    return PAIR_KINDS if with_bd else PAIR_KINDS[:2]
