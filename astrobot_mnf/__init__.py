"""astrobot-mnf: coordinate robotic fiber positioners with meta navigation functions.

The package is organised as a one-way pipeline (see ``docs/architecture.md``):
``layout`` -> ``kinematics`` -> ``collision`` -> ``scene`` -> ``potentials`` ->
``coordinator`` -> ``result`` -> ``verify`` / ``store`` / ``plot``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("astrobot-mnf")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
