"""The installed package's version, read on first use only."""

from __future__ import annotations

from functools import cache


@cache
def package_version() -> str:
    """The version of the installed ``astrobot-mnf`` (``0.0.0+unknown`` from a bare tree)."""
    # importlib.metadata costs 40 ms to import; only --version and file metadata ask
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("astrobot-mnf")
    except PackageNotFoundError:  # running from a source tree without installation
        return "0.0.0+unknown"
