"""Seeds: the one place a seed becomes random numbers.

A *field seed* ``S`` (``run --seed S``, or field ``i`` of a batch seeded ``B``:
:func:`field_seed`) drives two independent streams, spawned from
``numpy.random.SeedSequence(S)``: the target draw (:data:`TARGETS`) and the planner's
escape manoeuvres (:data:`PLANNER`). They used to be two ``default_rng(S)`` generators,
the same stream twice, so the planner's first escape angles repeated the target draw's
first numbers. Any other seeded draw (random catalogs, the motion shortener, the paper's
scenarios) takes one stream of its own seed through :func:`generator` as well.

numpy's ``Generator`` with its default bit generator (PCG64) and the methods the toolkit
uses (``uniform``, ``integers``, ``choice``, ``permutation``, ``random``) give the same
numbers on every machine (docs/reproducibility.md).
"""

from __future__ import annotations

import numpy as np

#: Stream numbers of a field seed (``SeedSequence(seed).spawn`` order).
TARGETS, PLANNER = 0, 1
_FIELD_STREAMS = 2
#: How a field seed becomes random numbers, as batch files record it (a batch begun under
#: another rule must not be resumed: its fields would not match a fresh run's).
FIELD_RULE = "targets, planner = SeedSequence(field seed).spawn(2)"


def field_seed(batch_seed: int, field_index: int) -> int:
    """The seed of field ``field_index`` of a batch seeded with ``batch_seed``.

    ``SeedSequence([batch_seed, field_index]).generate_state(1)[0]``: a 32-bit integer,
    independent of the engine, the worker count and the completion order.

    Parameters
    ----------
    batch_seed : int
        The ``--seed`` of the batch (>= 0).
    field_index : int
        Field number, 0-based.

    Returns
    -------
    int
        A seed in ``[0, 2**32)``.
    """
    ss = np.random.SeedSequence([int(batch_seed), int(field_index)])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def field_stream(seed: int, stream: int) -> np.random.Generator:
    """Stream ``stream`` (:data:`TARGETS` or :data:`PLANNER`) of field seed ``seed``."""
    if stream not in range(_FIELD_STREAMS):
        raise ValueError(f"stream: expected TARGETS or PLANNER, got {stream!r}")
    child = np.random.SeedSequence(int(seed)).spawn(_FIELD_STREAMS)[stream]
    return np.random.default_rng(child)


def generator(seed: int) -> np.random.Generator:
    """The one stream of a single-purpose seed (catalogs, shortener, paper scenarios)."""
    return np.random.default_rng(int(seed))
