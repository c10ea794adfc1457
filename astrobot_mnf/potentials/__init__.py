"""Potential fields: the meta navigation function (MNF) of the seed paper and the DNF baseline.

Every potential follows one protocol: ``prepare(scene, q0)`` once before a run,
then ``value(q, dist) -> (N,)`` and ``gradient(q, dist) -> (N, 2)``, each agent's
own potential and its gradient with respect to its own configuration.
"""

from astrobot_mnf.potentials.associations import Association
from astrobot_mnf.potentials.dnf import DNF
from astrobot_mnf.potentials.mnf import MNF
from astrobot_mnf.potentials.params import DNFParams, MNFParams

__all__ = ["Association", "DNF", "DNFParams", "MNF", "MNFParams"]
