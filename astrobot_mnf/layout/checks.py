"""Is the start of every field collision-free? Folded robots, offline robots, obstacles.

A layout is only usable if, with the collision buffer of the run, no two robots
collide in the configuration every field starts from (online robots folded,
offline robots at their parked angles), no robot touches an obstacle there and no
robot crosses the field boundary. Such a layout would "plan" with collisions at
step 0 and report them as a result; it is bad input instead, named here pair by
pair. ``layout hex`` and every command that reads a layout call :func:`check_start`.

The collision model is imported inside the functions: ``astrobot_mnf.collision``
itself imports the layout model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from astrobot_mnf.errors import LayoutError


@dataclass(frozen=True)
class StartCollision:
    """One collision in the start configuration.

    Attributes
    ----------
    kind : {"robot", "obstacle", "boundary"}
        What robot ``robot`` touches.
    robot : int
        Robot id.
    other : int or None
        The other robot's id, the obstacle id, or ``None`` for the boundary.
    clearance : float
        Signed clearance (mm, buffer included); negative.
    """

    kind: str
    robot: int
    other: int | None
    clearance: float


def _model(layout_or_model, buffer: float):
    from astrobot_mnf.collision import CollisionModel

    if isinstance(layout_or_model, CollisionModel):
        return layout_or_model
    return CollisionModel(layout_or_model, buffer=buffer)


def start_collisions(layout_or_model, buffer: float = 0.0) -> list[StartCollision]:
    """Every collision of the start configuration, the deepest first.

    Parameters
    ----------
    layout_or_model : Layout or CollisionModel
        The layout (a model is built with ``buffer``), or a model whose own buffer
        is used.
    buffer : float
        Collision buffer (mm) when a layout is given.

    Returns
    -------
    list of StartCollision
        Empty when the start is collision-free.
    """
    from astrobot_mnf.collision.kinds import kinds_of

    model = _model(layout_or_model, buffer)
    ids = model.arrays.ids
    c = model.clearances(model.arrays.parked, gradients=False)
    out = []
    for kind in kinds_of(model):
        values = kind.values(c)
        ri, _ = kind.robots(model)
        for p in np.flatnonzero(values < 0):
            _, other = kind.other(model, p)
            out.append(StartCollision(kind.meets, int(ids[ri[p]]), other, float(values[p])))
    out.sort(key=lambda s: s.clearance)
    return out


def _pose(model, rid: int) -> str:
    i = model.layout.index_of(rid)
    return "offline" if model.arrays.offline[i] else "folded"


def describe(model, col: StartCollision) -> str:
    """One collision in words: ``robots 3 (folded) and 4 (offline) overlap by 0.8 mm``."""
    depth = f"by {-col.clearance:.3g} mm"
    a = f"{col.robot} ({_pose(model, col.robot)})"
    if col.kind == "robot":
        return f"robots {a} and {col.other} ({_pose(model, col.other)}) overlap {depth}"
    if col.kind == "obstacle":
        kind = next(o.kind for o in model.layout.obstacles if o.id == col.other)
        return f"robot {a} overlaps {kind} {col.other} {depth}"
    return f"robot {a} crosses the field boundary (radius {model.field_radius:g} mm) {depth}"


def check_start(layout_or_model, buffer: float = 0.0, source: str | None = None) -> None:
    """Raise when the start configuration collides.

    Parameters
    ----------
    layout_or_model : Layout or CollisionModel
        As in :func:`start_collisions`.
    buffer : float
        Collision buffer (mm) when a layout is given.
    source : str, optional
        The layout file, prefixed to the message.

    Raises
    ------
    LayoutError
        Naming the deepest collision and how many there are, in one line.
    """
    model = _model(layout_or_model, buffer)
    cols = start_collisions(model)
    if not cols:
        return
    more = f"; {len(cols)} collisions in all" if len(cols) > 1 else ""
    buf = f" with a {model.buffer:g} mm buffer" if model.buffer else ""
    hint = ("reduce --buffer" if model.buffer else "increase the pitch or shrink the capsules") + (
        " or move the field boundary" if any(c.kind == "boundary" for c in cols) else ""
    )
    raise LayoutError(
        f"the start configuration collides{buf}: {describe(model, cols[0])}{more} ({hint})",
        source,
    )
