"""astrobot-mnf: coordinate robotic fiber positioners with meta navigation functions.

The package is one pipeline (see ``docs/architecture.md``): ``layout`` ->
``scenes`` -> ``potentials`` -> ``coordination`` -> ``FieldOutcome`` ->
``collision.verify`` / ``store`` / ``batch`` / ``viz``. The names below are the public
API; they are imported on first use, so ``import astrobot_mnf`` stays cheap.

>>> import astrobot_mnf as am
>>> layout = am.load_layout("demo-19")
>>> result = am.plan(layout, am.random_targets(layout, seed=3))
>>> result.completeness
1.0
"""

from importlib import import_module
from typing import TYPE_CHECKING

#: public name -> module that defines it
_API = {
    "load_layout": "astrobot_mnf.api",
    "load_targets": "astrobot_mnf.api",
    "random_targets": "astrobot_mnf.api",
    "plan": "astrobot_mnf.api",
    "verify": "astrobot_mnf.api",
    "run_batch": "astrobot_mnf.api",
    "load_batch": "astrobot_mnf.api",
    "load_result": "astrobot_mnf.api",
    "collision_model": "astrobot_mnf.api",
    "save": "astrobot_mnf.api",
    "plot": "astrobot_mnf.api",
    "recover": "astrobot_mnf.api",
    "RunConfig": "astrobot_mnf.coordination.config",
    "FieldOutcome": "astrobot_mnf.coordination.outcome",
    "Layout": "astrobot_mnf.layout.model",
    "Targets": "astrobot_mnf.targets.io",
    "InputError": "astrobot_mnf.errors",
}

__all__ = ["__version__", *_API]

if TYPE_CHECKING:
    # What type checkers see: the same names, imported eagerly (``X as X`` re-exports
    # them). At run time they are imported on first use by ``__getattr__`` below, which
    # is hidden from type checkers so that a misspelt name is an error, not ``Any``;
    # tests/test_typing.py keeps these imports equal to ``_API``.
    from astrobot_mnf.api import collision_model as collision_model
    from astrobot_mnf.api import load_batch as load_batch
    from astrobot_mnf.api import load_layout as load_layout
    from astrobot_mnf.api import load_result as load_result
    from astrobot_mnf.api import load_targets as load_targets
    from astrobot_mnf.api import plan as plan
    from astrobot_mnf.api import plot as plot
    from astrobot_mnf.api import random_targets as random_targets
    from astrobot_mnf.api import recover as recover
    from astrobot_mnf.api import run_batch as run_batch
    from astrobot_mnf.api import save as save
    from astrobot_mnf.api import verify as verify
    from astrobot_mnf.coordination.config import RunConfig as RunConfig
    from astrobot_mnf.coordination.outcome import FieldOutcome as FieldOutcome
    from astrobot_mnf.errors import InputError as InputError
    from astrobot_mnf.layout.model import Layout as Layout
    from astrobot_mnf.targets.io import Targets as Targets

    __version__: str
else:

    def __getattr__(name: str) -> object:
        if name == "__version__":
            from astrobot_mnf.version import package_version

            globals()["__version__"] = value = package_version()
            return value
        if name in _API:
            value = getattr(import_module(_API[name]), name)
            globals()[name] = value
            return value
        raise AttributeError(f"module 'astrobot_mnf' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
