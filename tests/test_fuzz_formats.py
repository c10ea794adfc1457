"""Fuzz harness, part 2: the other file formats we read (issue 26).

Catalogs (JSON documents mutated at random, CSV cells replaced at random) go through
``assign``; result and batch HDF5 files, and the trajectories stored in them, with
random bytes overwritten, go through ``am.load_result`` / ``report`` in a child
process (a corrupt HDF5 file must not crash the HDF5 library under us: a
segmentation fault fails the example). Every case ends with exit 0 or 2, no
traceback, and the input unchanged. The short profile runs in the normal suite,
``-m slow`` runs many more examples.
"""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from astrobot_mnf.assignment import random_catalog, save_catalog
from astrobot_mnf.layout import preset_layout
from tests.fuzz_support import mutated
from tests.hardening_support import REPO, cli, digest

SHORT = settings(
    max_examples=5,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
LONG = settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
_counter = itertools.count()


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A small valid catalog (JSON and CSV), a result file with trajectories, a batch file."""
    d = tmp_path_factory.mktemp("formats")
    layout = preset_layout("demo-19")
    cat = random_catalog(layout, 30, seed=3)
    save_catalog(cat, d / "cat.json")
    save_catalog(cat, d / "cat.csv")
    r = subprocess.run(
        [sys.executable, "-m", "astrobot_mnf.cli.main", "run", "demo-19", "--seed", "1"]
        + ["--out", "r.h5", "--trajectories", "t.json", "-q"],
        cwd=d,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    b = subprocess.run(
        [sys.executable, "-m", "astrobot_mnf.cli.main", "batch", "demo-19", "--fields", "2"]
        + ["--workers", "1", "--keep-paths", "--out", "b.h5", "-q"],
        cwd=d,
        capture_output=True,
        text=True,
    )
    assert b.returncode == 0, b.stderr
    return d


def _write(directory, suffix: str, data: bytes):
    p = directory / f"case{next(_counter)}{suffix}"
    p.write_bytes(data)
    return p


def _assign_case(capsys, files, path):
    before = digest(path)
    out = files / f"out{next(_counter)}.csv"
    rc, _, err = cli(capsys, "assign", "demo-19", path, "-o", out, "-q")
    assert rc in (0, 2), err
    assert "Traceback" not in err
    assert digest(path) == before


def _json_catalog(draw, files):
    doc = json.loads((files / "cat.json").read_text())
    return json.dumps(draw(mutated(doc)))


def _csv_catalog(draw, files):
    rows = (files / "cat.csv").read_text().splitlines()
    cell = st.one_of(
        st.sampled_from(["", "nan", "inf", "-1", "1e309", "0", "boss", "x", '"', "1,2"]),
        st.text(max_size=6),
    )
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(rows) - 1))
        cells = rows[i].split(",")
        cells[draw(st.integers(0, len(cells) - 1))] = draw(cell)
        rows[i] = ",".join(cells)
    return "\n".join(rows) + "\n"


def _catalog(capsys, files, data):
    kind = data.draw(st.sampled_from(["json", "csv"]))
    text = _json_catalog(data.draw, files) if kind == "json" else _csv_catalog(data.draw, files)
    _assign_case(capsys, files, _write(files, f".{kind}", text.encode("utf-8", "surrogatepass")))


@SHORT
@given(data=st.data())
def test_fuzz_catalogs(capsys, files, data):
    _catalog(capsys, files, data)


@pytest.mark.slow
@LONG
@given(data=st.data())
def test_fuzz_catalogs_long(capsys, files, data):
    _catalog(capsys, files, data)


# -- HDF5 files with bytes overwritten: read in a child process ----------------------
_READ = """
import sys
from astrobot_mnf.cli.main import main
import astrobot_mnf as am
from astrobot_mnf.errors import InputError
path, kind, out = sys.argv[1:4]
if kind == "result":
    try:
        r = am.load_result(path)
        r.summary()
    except InputError as exc:
        print("astrobot-mnf: error:", exc, file=sys.stderr)
        sys.exit(2)
    sys.exit(0)
sys.exit(main(["report", path, "-o", out, "-q"]))
"""


def _corrupt(data: bytes, edits) -> bytes:
    b = bytearray(data)
    for at, value in edits:
        b[at % len(b)] = value
    return bytes(b)


def _hdf5_case(files, source: str, kind: str, edits):
    path = _write(files, ".h5", _corrupt((files / source).read_bytes(), edits))
    before = digest(path)
    r = subprocess.run(
        [sys.executable, "-c", _READ, str(path), kind, str(files / f"rep{next(_counter)}")],
        cwd=files,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode in (0, 2), (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr, r.stderr[-2000:]
    assert digest(path) == before


_edits = st.lists(st.tuples(st.integers(0, 2**31), st.integers(0, 255)), min_size=1, max_size=12)


@settings(max_examples=4, deadline=None, suppress_health_check=list(HealthCheck))
@given(edits=_edits, which=st.sampled_from([("r.h5", "result"), ("b.h5", "batch")]))
# the two cases the long run found (an attribute message's version byte): tracebacks
@example(edits=[(1120, 0)], which=("r.h5", "result"))
@example(edits=[(1120, 0)], which=("b.h5", "batch"))
def test_fuzz_hdf5_files(files, edits, which):
    _hdf5_case(files, *which, edits)


@pytest.mark.slow
@settings(max_examples=120, deadline=None, suppress_health_check=list(HealthCheck))
@given(edits=_edits, which=st.sampled_from([("r.h5", "result"), ("b.h5", "batch")]))
def test_fuzz_hdf5_files_long(files, edits, which):
    _hdf5_case(files, *which, edits)
