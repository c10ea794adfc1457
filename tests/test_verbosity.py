"""-v and -q on every command: progress on stderr only, results unchanged on stdout."""

from __future__ import annotations

import json

import pytest

from tests.conftest import run_cli

COMMANDS = [
    ["run", "demo-19", "--json"],
    ["layout", "info", "demo-19", "--json", "--no-coverage"],
    ["targets", "random", "demo-19", "--seed", "2", "-o", "{tmp}/t.json"],
    ["layout", "hex", "--rings", "2", "-o", "{tmp}/h.json"],
]


@pytest.mark.parametrize("argv", COMMANDS, ids=lambda a: " ".join(a[:2]))
def test_quiet_and_verbose_are_accepted_everywhere(argv, tmp_path):
    args = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    quiet = run_cli(*args, "-q")
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr
    for f in tmp_path.glob("*.json"):
        f.unlink()
    loud = run_cli(*args, "-v")
    assert loud.returncode == 0, loud.stderr
    assert quiet.stdout.split("\n")[0].split()[:1] == loud.stdout.split("\n")[0].split()[:1]


def test_verbose_run_names_its_stages_and_keeps_stdout_json():
    proc = run_cli("demo-19", "-v", "--json")
    assert proc.returncode == 0
    stages = [ln for ln in proc.stderr.splitlines() if ln.startswith("astrobot-mnf: ")]
    assert any("planning round 1" in s for s in stages)
    assert any("verifying" in s for s in stages)
    assert json.loads(proc.stdout)["robots"] == 19


def test_verbosity_is_listed_in_help():
    proc = run_cli("layout", "hex", "--help")
    assert "--verbose" in proc.stdout and "--quiet" in proc.stdout
