"""CLI: help, version, layout commands, README/CI agreement."""

from __future__ import annotations

import json
import re

import pytest

from astrobot_mnf import __version__
from astrobot_mnf.layout import load_layout
from tests.conftest import REPO, run_cli


def test_version():
    proc = run_cli("--version")
    assert proc.returncode == 0 and __version__ in proc.stdout


@pytest.mark.parametrize(
    "args",
    [
        ["--help"],
        ["layout", "--help"],
        ["layout", "hex", "--help"],
        ["layout", "info", "--help"],
        ["layout", "preset", "--help"],
        ["run", "--help"],
    ],
)
def test_help_everywhere(args):
    proc = run_cli(*args)
    assert proc.returncode == 0 and "usage:" in proc.stdout


def test_layout_info_json_sdss():
    proc = run_cli("layout", "info", REPO / "layouts/sdss-v-like.json", "--json")
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout)
    assert info["robots"] == 487 and info["obstacles"] == 102
    for key in (">=1", ">=2", ">=3"):
        assert isinstance(info["coverage"][key], float) and 0 < info["coverage"][key] <= 1


def test_layout_hex_writes_valid_file(tmp_path):
    out = tmp_path / "g.json"
    proc = run_cli(
        "layout", "hex", "--rings", "3", "--geometry", "moons", "--fiducial-every", "2", "-o", out
    )
    assert proc.returncode == 0, proc.stderr
    lay = load_layout(out)
    assert lay.n_robots + len(lay.obstacles) == 37 and len(lay.obstacles) > 0


def test_layout_preset_5000(tmp_path):
    out = tmp_path / "d.json"
    proc = run_cli("layout", "preset", "desi-5000", "-o", out)
    assert proc.returncode == 0, proc.stderr
    assert load_layout(out).n_robots > 4500


@pytest.mark.parametrize(
    "args, needle",
    [
        (["layout", "hex", "--rings", "-3", "-o", "x.json"], "rings"),
        (["layout", "hex", "--rings", "3", "--pitch", "2", "-o", "x.json"], "pitch"),
        (["layout", "hex", "--rings", "x", "-o", "x.json"], "invalid int"),
        (["layout", "info"], "required"),
        (["layout", "info", "no-such-preset"], "no bundled layout"),
        (["layout", "frobnicate"], "invalid choice"),
    ],
)
def test_cli_bad_input_exit_2(args, needle, tmp_path):
    proc = run_cli(*args, cwd=tmp_path)
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_unwritable_output(tmp_path):
    proc = run_cli("layout", "hex", "--rings", "1", "-o", tmp_path / "nodir" / "x.json")
    assert proc.returncode == 2 and "cannot write" in proc.stderr


def test_readme_commands_match_ci():
    readme = (REPO / "README.md").read_text()
    blocks = re.findall(r"```bash\n(.*?)\n```", readme, flags=re.S)
    main_cmd, test_cmd = blocks[0].strip(), blocks[1].strip()
    assert "astrobot-mnf" in main_cmd and "pytest" in test_cmd
    ci = (REPO / ".ci" / "run").read_text()
    assert test_cmd in ci.splitlines()
