"""Settings typed on the command line: ``NAME=VALUE`` for ``--set``, ``NAME=V1,V2`` for ``--sweep``.

Values are converted to the type of the :class:`~astrobot_mnf.coordination.RunConfig`
setting of that name (``mnf.lambda2`` for a nested one) and validated by it, so
``run`` and ``batch`` accept exactly the same settings with the same messages.
"""

from __future__ import annotations

from astrobot_mnf.coordination.config import LEGACY_NAMES, RunConfig, setting_names
from astrobot_mnf.errors import InputError


def _setting_kind(name: str) -> str:
    # the dataclasses use postponed annotations, so their field types are strings
    types = setting_names()
    if name == "seed":
        raise InputError(
            "--sweep/--set: 'seed' is not a setting here; use --seed (each field's seed "
            "draws its targets and seeds its planner)"
        )
    if name in LEGACY_NAMES:
        raise InputError(f"--sweep/--set: unknown setting {name!r} (it is {LEGACY_NAMES[name]!r})")
    if name not in types:
        known = ", ".join(n for n in types if n != "seed")
        raise InputError(f"--sweep/--set: unknown setting {name!r} (known: {known})")
    return types[name]


def parse_value(name: str, text: str):
    """Convert the text of a setting value to the type of that RunConfig field.

    Parameters
    ----------
    name : str
        A :class:`~astrobot_mnf.coordination.RunConfig` setting (``mnf.alpha`` for a
        nested one).
    text : str
        The value as typed on the command line.

    Returns
    -------
    object
        ``int``, ``float``, ``str``, ``bool`` or ``None`` (``"none"`` for an optional).

    Raises
    ------
    InputError
        Unknown name, or a value that does not convert or fails validation.
    """
    kind = _setting_kind(name)
    t = text.strip()
    try:
        if "None" in kind and t.lower() == "none":
            value = None
        elif kind.startswith("bool"):
            if t.lower() not in ("true", "false", "1", "0"):
                raise ValueError(t)
            value = t.lower() in ("true", "1")
        elif kind.startswith("int"):
            value = int(t)
        elif kind.startswith("float"):
            value = float(t)
        else:
            value = t
    except ValueError:
        raise InputError(f"{name}: cannot read {text!r} as {kind}") from None
    RunConfig().with_values({name: value})  # validates; raises InputError
    return value


def parse_assignment(spec: str, many: bool) -> tuple[str, list]:
    """Parse ``NAME=V`` (``many=False``) or ``NAME=V1,V2,...`` (``many=True``)."""
    opt = "--sweep" if many else "--set"
    name, sep, values = spec.partition("=")
    name = name.strip()
    if not sep or not name or not values.strip():
        raise InputError(f"{opt}: expected NAME={'V1,V2,...' if many else 'VALUE'}, got {spec!r}")
    parts = [v for v in values.split(",")] if many else [values]
    if any(not p.strip() for p in parts):
        raise InputError(f"{opt}: empty value in {spec!r}")
    parsed = [parse_value(name, p) for p in parts]
    if len(set(map(repr, parsed))) != len(parsed):
        raise InputError(f"{opt}: repeated value in {spec!r}")
    return name, parsed
