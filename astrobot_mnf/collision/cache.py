"""The one cache of collision models: a layout's neighbour lists are built once.

Building a :class:`~astrobot_mnf.collision.model.CollisionModel` searches every
robot's neighbours; the Python API (``astrobot_mnf.collision_model``, ``plan``,
``verify``, ``random_targets``) and the trajectory builder, which ask for the model
of one layout again and again, take it from :data:`MODELS`.
"""

from __future__ import annotations

import operator

from astrobot_mnf.collision.model import CollisionModel


class ModelCache:
    """The ``size`` most recently used collision models, by layout and buffer.

    Parameters
    ----------
    size : int
        How many models are held (>= 1).

    Notes
    -----
    Models are **held**, not dropped: the cache keeps a strong reference to every
    model it holds (and so to its layout), whether or not any caller still uses it,
    until ``size`` other (layout, buffer) pairs have been asked for since its last
    use; then the least recently used model is let go, and asking for it again
    builds a new one.

    A layout is looked up by identity first, then by equality (the same robots,
    obstacles, boundary and names), so a layout read twice from one file shares one
    model: the comparison takes milliseconds on 5000 robots, building the model far
    longer. The cache is not locked; two threads that miss at once each build a
    model, and both models are correct.
    """

    def __init__(self, size: int = 4):
        if size < 1:
            raise ValueError(f"size: expected >= 1, got {size!r}")
        self.size = size
        self._entries: list[tuple[object, float, CollisionModel]] = []  # least recent first

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, layout, buffer_mm: float = 0.0) -> CollisionModel:
        """The model of ``layout`` with ``buffer_mm``, built on a miss.

        Parameters
        ----------
        layout : Layout
        buffer_mm : float
            Collision buffer (mm) added to every capsule radius.

        Returns
        -------
        CollisionModel
        """
        for same in (operator.is_, operator.eq):
            for k, (held, buffer, model) in enumerate(self._entries):
                if buffer == buffer_mm and same(held, layout):
                    self._entries.append(self._entries.pop(k))
                    return model
        model = CollisionModel(layout, buffer=buffer_mm)
        self._entries.append((layout, buffer_mm, model))
        del self._entries[: -self.size]
        return model


#: The package's cache, shared by every caller in the process.
MODELS = ModelCache()


def collision_model(layout, buffer_mm: float = 0.0) -> CollisionModel:
    """The model of ``layout`` with ``buffer_mm`` from :data:`MODELS`."""
    return MODELS.get(layout, buffer_mm)
