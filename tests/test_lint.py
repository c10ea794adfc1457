"""The tree stays lint-clean and ruff-formatted (ruff comes with the test extras)."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import REPO


def _ruff():
    # prefer the ruff of this interpreter's environment (the CI virtual environment)
    return shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")


@pytest.mark.parametrize("args", [["check", "."], ["format", "--check", "."]])
def test_ruff(args):
    exe = _ruff()
    if exe is None:
        pytest.skip("ruff is not installed")
    proc = subprocess.run([exe, *args], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
