"""Command-line usability: -v/-q before the command, unknown commands, ``version``,
defaults in ``--help``, the default name of ``layout hex``, the package metadata."""

from __future__ import annotations

import argparse
import json
import re
import shutil
import tomllib

import pytest

from astrobot_mnf import __version__
from astrobot_mnf.cli.main import build_parser
from astrobot_mnf.layout import bundled_layout_path, load_layout
from tests.conftest import REPO, run_cli
from tests.hardening_support import assert_one_line_error, cli

BATCH = ["batch", "demo-19", "--fields", "1", "--workers", "1", "--set", "max_steps=60"]


@pytest.mark.parametrize("where", ["before", "after"])
def test_verbose_and_quiet_before_or_after_the_command(tmp_path, where):
    def batch(flag, out):
        args = [*BATCH, "--out", tmp_path / out]
        return run_cli(*([flag, *args] if where == "before" else [*args, flag]))

    loud = batch("-v", "v.h5")
    assert loud.returncode == 0, loud.stderr
    assert "unrecognized" not in loud.stderr
    assert any(ln.startswith("astrobot-mnf: planning round 1") for ln in loud.stderr.splitlines())
    quiet = batch("-q", "q.h5")
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr


def test_global_options_are_listed_in_the_top_level_help():
    proc = run_cli("--help")
    assert proc.returncode == 0
    for needle in ("-v, --verbose", "-q, --quiet", "--version", "version "):
        assert needle in proc.stdout, needle


@pytest.mark.parametrize(
    "word, needle",
    [
        ("bacth", "unknown command 'bacth' (did you mean 'batch'?)"),
        ("layuot", "unknown command 'layuot' (did you mean 'layout'?)"),
        ("demo-91", "unknown command or layout 'demo-91' (did you mean 'demo-19'?)"),
        ("frobnicate", "unknown command or layout 'frobnicate' (commands: run, layout,"),
    ],
)
def test_an_unknown_command_is_a_usage_error(capsys, word, needle):
    rc, out, err = cli(capsys, word, "demo-19", "--fields", "1")
    assert_one_line_error(rc, err, needle)
    assert out == ""
    rc, _, err = cli(capsys, "-v", word)  # after a global option too
    assert_one_line_error(rc, err, needle)


def test_version_command_and_option(capsys):
    for argv in (["version"], ["--version"], ["-q", "version"]):
        rc, out, err = cli(capsys, *argv)
        assert (rc, out, err) == (0, f"astrobot-mnf {__version__}\n", ""), argv
    rc, _, err = cli(capsys, "version", "extra")
    assert_one_line_error(rc, err, "unrecognized arguments: extra")


def test_the_implicit_run_takes_files_and_bundled_names(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shutil.copy(bundled_layout_path("demo-19"), tmp_path / "mine")  # a file without .json
    for argv in (
        ["demo-19"],
        [bundled_layout_path("demo-19")],
        ["mine"],
        ["-q", "demo-19"],
        ["-v", "demo-19"],
    ):
        rc, out, err = cli(capsys, *argv, "--seed", "1", "--set", "max_steps=60", "--json")
        assert rc == 0, (argv, err)
        assert json.loads(out)["robots"] == 19
    # a path that does not exist is still the run's layout: the run names the file
    rc, _, err = cli(capsys, "missing.json")
    assert_one_line_error(rc, err, "missing.json")
    assert "unknown command" not in err


def _leaves(parser, path=()):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
    for a in subs:
        for name, child in a.choices.items():
            yield from _leaves(child, (*path, name))


def test_seeds_and_every_valued_option_show_their_default_in_help():
    leaves = dict(_leaves(build_parser(None)))
    with_seeds = [path for path, p in leaves.items() if "--seeds" in p._option_string_actions]
    assert with_seeds, "no command has --seeds"
    for path in with_seeds:
        text = leaves[path].format_help()
        line = re.search(r"--seeds SEEDS\s+(.*?)(?=\n  -|\Z)", text, flags=re.S)
        assert line and "(default: 2)" in " ".join(line.group(1).split()), (path, text)
    for path, p in leaves.items():
        for action in p._actions:
            value = action.default
            takes_value = action.option_strings and action.nargs != 0 and action.help
            if takes_value and isinstance(value, int | float) and not isinstance(value, bool):
                assert "default" in action.help, (path, action.option_strings)


@pytest.mark.parametrize(
    "args, name",
    [
        (["--rings", "2"], "hex-sdss-v-r2"),
        (["--diameter", "120", "--geometry", "moons"], "hex-moons-d120"),
        (["--rings", "2", "--name", "my grid"], "my grid"),
    ],
)
def test_layout_hex_has_a_name_without_name(capsys, tmp_path, args, name):
    out = tmp_path / "h.json"
    rc, _, err = cli(capsys, "layout", "hex", *args, "-o", out)
    assert rc == 0, err
    assert load_layout(out).name == name


def test_package_metadata_status_python_and_numba_bound():
    import numba

    meta = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    classifiers = meta["classifiers"]
    assert any(c.startswith("Development Status :: ") for c in classifiers)
    assert "Programming Language :: Python :: 3.11" in classifiers
    (numba_dep,) = [d for d in meta["dependencies"] if d.startswith("numba")]
    bound = re.fullmatch(r"numba>=[\d.]+,<(\d+)\.(\d+)", numba_dep)
    assert bound, numba_dep
    installed = tuple(int(x) for x in numba.__version__.split(".")[:2])
    assert installed < (int(bound[1]), int(bound[2])), (numba.__version__, numba_dep)
