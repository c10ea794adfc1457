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

#: public name -> module that defines it
_API = {
    "load_layout": "astrobot_mnf.api",
    "load_targets": "astrobot_mnf.api",
    "random_targets": "astrobot_mnf.api",
    "plan": "astrobot_mnf.api",
    "verify": "astrobot_mnf.api",
    "run_batch": "astrobot_mnf.api",
    "load_batch": "astrobot_mnf.api",
    "collision_model": "astrobot_mnf.api",
    "save": "astrobot_mnf.api",
    "plot": "astrobot_mnf.api",
    "RunConfig": "astrobot_mnf.coordination.config",
    "FieldOutcome": "astrobot_mnf.coordination.outcome",
    "Layout": "astrobot_mnf.layout.model",
    "Targets": "astrobot_mnf.targets.io",
    "InputError": "astrobot_mnf.errors",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    if name == "__version__":
        from astrobot_mnf.version import package_version

        globals()["__version__"] = value = package_version()
        return value
    if name in _API:
        value = getattr(import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'astrobot_mnf' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
