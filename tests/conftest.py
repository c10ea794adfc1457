"""Shared fixtures: small layouts built in memory or read from the bundled files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from astrobot_mnf.layout import bundled_layout_path, load_layout

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def demo_layout():
    """The bundled 19-robot layout."""
    return load_layout(bundled_layout_path("demo-19"))


@pytest.fixture(scope="session")
def sdss_layout():
    """The bundled SDSS-V-like layout (487 robots)."""
    return load_layout(bundled_layout_path("sdss-v-like"))


def run_cli(*args, cwd=None, timeout=300):
    """Run ``astrobot-mnf`` in a subprocess; returns the CompletedProcess."""
    return subprocess.run(
        [sys.executable, "-m", "astrobot_mnf.cli.main", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
    )
