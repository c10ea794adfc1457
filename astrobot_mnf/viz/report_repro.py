"""The command that plans one field of a batch alone, exactly as the batch planned it.

A batch field's seed ``S`` both draws its random targets and seeds the planner, and
its configuration is the batch's base configuration plus the field's swept values
(``batch/engines.py``: ``RunConfig.from_dict({**config, **params, "seed": S})``). So

    astrobot-mnf run LAYOUT --seed S [--targets FILE] --set NAME=VALUE ...

with every setting that differs from the :class:`RunConfig` defaults reproduces the
field: same targets, same per-robot outcome, same step count
(``tests/test_cli_run.py::test_run_seed_reproduces_the_batch_field_of_that_seed``).
"""

from __future__ import annotations

import json
import shlex
from pathlib import Path

from astrobot_mnf.atomic import write_text_atomic

#: Name of the layout file written beside the report when the batch's layout is not
#: one of the bundled presets.
LAYOUT_FILE = "layout.json"


def _canon(doc) -> str:
    return json.dumps(doc, sort_keys=True, separators=(",", ":"))


def bundled_layout_name(layout_doc: dict) -> str | None:
    """Name of the bundled layout whose JSON equals ``layout_doc``, or None.

    Parameters
    ----------
    layout_doc : dict
        A layout as its JSON dictionary (a batch file's ``layout`` attribute).

    Returns
    -------
    str or None
    """
    from astrobot_mnf.layout import layout_to_dict, load_layout
    from astrobot_mnf.layout.presets import bundled_layout_path, bundled_layouts

    want = _canon(layout_doc)
    name = layout_doc.get("name")
    # The preset of the same name first: usually the only file that needs loading.
    names = sorted(bundled_layouts(), key=lambda n: n != name)
    for n in names:
        if _canon(layout_to_dict(load_layout(bundled_layout_path(n)))) == want:
            return n
    return None


def layout_argument(layout_doc: dict, outdir: Path) -> str:
    """The ``LAYOUT`` argument of a reproduce command.

    A bundled layout is named; any other layout is written to ``outdir/layout.json``
    and that path is returned (as given, so it works from the directory the report
    was made in).
    """
    name = bundled_layout_name(layout_doc)
    if name is not None:
        return name
    path = Path(outdir) / LAYOUT_FILE
    write_text_atomic(path, json.dumps(layout_doc, indent=1) + "\n")  # never through a link
    return str(path)


def _text(value) -> str:
    """A setting value as ``coordination.settings.parse_value`` reads it back to the same value."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def config_overrides(base: dict, params: dict) -> dict:
    """Settings of a field that differ from the ``RunConfig`` defaults (seed excluded).

    Parameters
    ----------
    base : dict
        The batch's base configuration (``spec["config"]``).
    params : dict
        The field's swept values.

    Returns
    -------
    dict
        ``name -> value`` in ``RunConfig`` field order.
    """
    from astrobot_mnf.coordination.config import RunConfig

    defaults = RunConfig().to_dict()
    merged = {**base, **params}
    return {
        k: merged[k]
        for k in defaults
        if k != "seed" and k in merged and _text(merged[k]) != _text(defaults[k])
    }


def reproduce_command(layout_arg: str, seed: int, targets: str, overrides: dict) -> str:
    """The shell command that plans one batch field alone.

    Parameters
    ----------
    layout_arg : str
        Bundled layout name or layout file path.
    seed : int
        The field seed (planner seed; also the target seed of a random field).
    targets : str
        The field's targets file, '' for a random field.
    overrides : dict
        :func:`config_overrides` of the field.

    Returns
    -------
    str
        A ``shlex``-quoted command line.
    """
    argv = ["astrobot-mnf", "run", layout_arg, "--seed", str(int(seed))]
    if targets:
        argv += ["--targets", targets]
    for k, v in overrides.items():
        argv += ["--set", f"{k}={_text(v)}"]
    return shlex.join(argv)
