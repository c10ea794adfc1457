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

The public API takes seeds the scikit-learn way (:func:`as_seed`): ``None``, an integer,
a ``numpy.random.SeedSequence`` or a ``numpy.random.Generator``. Files and the command
line record a seed as an integer, so each of these becomes one integer seed at the API
boundary, and the rest of the toolkit only ever sees integers.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np

from astrobot_mnf.errors import InputError

#: What a public ``seed`` argument accepts (see :func:`as_seed`).
SeedLike: TypeAlias = int | np.integer | np.random.SeedSequence | np.random.Generator | None
#: Integer seeds made up from ``None``, a ``SeedSequence`` or a ``Generator`` lie in
#: ``[0, SEED_BOUND)``, the range of :func:`field_seed`.
SEED_BOUND = 2**32

#: Stream numbers of a field seed (``SeedSequence(seed).spawn`` order). LOCAL, the
#: residual-cluster planner's samples, came later: a child's spawn key is its index
#: alone, so ``spawn(3)`` begins with the two children of ``spawn(2)`` (the rule below).
TARGETS, PLANNER, LOCAL = 0, 1, 2
_FIELD_STREAMS = 3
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
    """Stream ``stream`` (:data:`TARGETS`, :data:`PLANNER`, :data:`LOCAL`) of field ``seed``."""
    if stream not in range(_FIELD_STREAMS):
        raise ValueError(f"stream: expected TARGETS, PLANNER or LOCAL, got {stream!r}")
    child = np.random.SeedSequence(int(seed)).spawn(_FIELD_STREAMS)[stream]
    return np.random.default_rng(child)


def generator(seed: int) -> np.random.Generator:
    """The one stream of a single-purpose seed (catalogs, shortener, paper scenarios)."""
    return np.random.default_rng(int(seed))


def as_seed(seed: SeedLike, name: str = "seed") -> int:
    """The integer seed that a public ``seed`` argument stands for.

    Files, batch specifications and the command line record seeds as integers, so every
    accepted form becomes one integer here, at the API boundary:

    - an integer ``>= 0`` (a Python or numpy integer) is itself: the same integer gives
      the same field, bit for bit, as ``--seed`` with that integer;
    - ``None`` draws a fresh seed from the operating system's entropy (the result
      records it, so the run can still be repeated);
    - a ``numpy.random.SeedSequence`` gives its first 32-bit state word
      (``generate_state(1)``): the same sequence always gives the same seed;
    - a ``numpy.random.Generator`` draws the seed from itself
      (``integers(0, 2**32)``), so it advances: successive calls with one generator
      give different seeds, in a sequence fixed by the generator's own seed.

    Parameters
    ----------
    seed : None, int, numpy.random.SeedSequence or numpy.random.Generator
        The seed as the caller gave it.
    name : str
        The argument's name, for the error message.

    Returns
    -------
    int
        A seed ``>= 0`` (in ``[0, 2**32)`` when made up).

    Raises
    ------
    InputError
        Anything else (a float, a bool, a negative integer, a legacy ``RandomState``),
        with a message naming ``name`` and the value.
    """
    if seed is None:
        seed = np.random.SeedSequence()
    if isinstance(seed, np.random.SeedSequence):
        return int(seed.generate_state(1, dtype=np.uint32)[0])
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(0, SEED_BOUND, dtype=np.uint64))
    if isinstance(seed, int | np.integer) and not isinstance(seed, bool | np.bool_) and seed >= 0:
        return int(seed)
    raise InputError(
        f"{name}: expected None, an integer >= 0, a numpy SeedSequence or a numpy "
        f"Generator, got {seed!r}"
    )
