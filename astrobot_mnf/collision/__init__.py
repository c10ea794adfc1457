"""Collision engine: capsule models, neighbour pairs, clearances, FCL verification.

``CollisionModel(layout, buffer)`` is built once per layout; ``model.clearances``
is the vectorized numpy kernel, ``fcl_backend.fcl_clearances(model, angles)`` the same
through python-fcl (the checker of record), and :func:`verify` certifies whole
trajectories, between samples included. See ``docs/collision.md``.
"""

from astrobot_mnf.collision.clearance import Clearances
from astrobot_mnf.collision.model import CollisionMasks, CollisionModel
from astrobot_mnf.collision.verify import Collision, VerifyReport, verify

__all__ = ["CollisionModel", "CollisionMasks", "Clearances", "verify", "VerifyReport", "Collision"]
