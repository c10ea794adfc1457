"""Fuzz harness (issue 11): layouts, targets files and argument lists, generated at random.

Every generated case must end with exit 0 or 2, never a traceback, and leave every
input file byte for byte as it was. Cases run in-process through
``astrobot_mnf.cli.main.main`` (an unexpected exception fails the example; a few
cases also run as subprocesses). The short profile runs in the normal suite; the
long one (``-m slow``) runs many more examples.

Work is kept small: planning runs get ``--max-steps 3``, batches ``--fields 1``
and ``--workers 1``, grids at most a few rings.
"""

from __future__ import annotations

import copy
import itertools
import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.layout import layout_to_dict, preset_layout
from astrobot_mnf.targets import random_targets
from tests.conftest import run_cli
from tests.hardening_support import cli, digest

SHORT = settings(
    max_examples=6,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
LONG = settings(
    max_examples=300,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
BASE_LAYOUT = layout_to_dict(preset_layout("demo-19"))
_counter = itertools.count()

# -- values and documents --------------------------------------------------------
json_scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from([0, -1, 1e308, -1e-308, 1e-12, 360.0, 720.0, 180.0]),
    st.text(max_size=8),
)
json_values = st.recursive(
    json_scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=8,
)


def _paths(doc, prefix=()):
    """Every (path, value) of a JSON document."""
    yield prefix, doc
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for k, v in enumerate(doc[:3]):
            yield from _paths(v, (*prefix, k))


@st.composite
def mutated(draw, base):
    """``base`` with one to three values replaced, deleted or scaled."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p, _ in _paths(doc) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        key = path[-1]
        action = draw(st.sampled_from(["set", "delete", "scale"]))
        if action == "delete":
            del parent[key]
        elif action == "scale" and isinstance(parent[key], int | float):
            parent[key] = parent[key] * draw(st.sampled_from([0, -1, 0.5, 2, 1e6]))
        else:
            parent[key] = draw(json_values)
    return doc


def _write(tmp, suffix, text) -> str:
    path = tmp / f"case{next(_counter)}{suffix}"
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return str(path)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def targets_doc():
    t = random_targets(CollisionModel(preset_layout("demo-19")), 0)
    return {
        "format": "astrobot-mnf-targets",
        "version": 1,
        "layout": "demo-19",
        "robots": 19,
        "targets": [
            {"robot": int(r), "x": float(x), "y": float(y)}
            for r, (x, y) in zip(t.robot_ids, t.xy, strict=True)
        ],
    }


def _check(capsys, argv, inputs):
    before = {p: digest(p) for p in inputs}
    rc, _, err = cli(capsys, *argv)
    assert rc in (0, 2), (argv, rc, err[-2000:])
    assert "Traceback" not in err, (argv, err[-2000:])
    if rc == 2:
        assert err.strip(), argv  # an error always says why
    for p, h in before.items():
        assert digest(p) == h, (argv, "modified an input", p)
    return rc, _, err


# -- layouts ---------------------------------------------------------------------
def _layout_case(capsys, tmp, doc, command):
    text = json.dumps(doc, allow_nan=True)
    path = _write(tmp, ".json", text)
    argv = {
        "info": ["layout", "info", path, "--no-coverage", "--json"],
        "run": ["run", path, "--max-steps", "3", "--json"],
        "targets": ["targets", "random", path, "-o", str(tmp / "t_out.json")],
    }[command]
    _check(capsys, argv, [path])


@SHORT
@given(doc=mutated(BASE_LAYOUT), command=st.sampled_from(["info", "run", "targets"]))
def test_fuzz_layouts(capsys, tmp, doc, command):
    _layout_case(capsys, tmp, doc, command)


@pytest.mark.slow
@LONG
@given(doc=mutated(BASE_LAYOUT), command=st.sampled_from(["info", "run", "targets"]))
def test_fuzz_layouts_long(capsys, tmp, doc, command):
    _layout_case(capsys, tmp, doc, command)


# -- targets files ---------------------------------------------------------------
csv_cells = st.one_of(
    st.integers(-5, 40).map(str), st.floats().map(repr), st.text(max_size=5), st.just("")
)
csv_text = st.builds(
    lambda header, rows, meta: (
        meta + ",".join(header) + "\n" + "\n".join(",".join(r) for r in rows)
    ),
    st.lists(
        st.sampled_from(["robot", "x", "y", "alpha", "beta", "z", ""]), min_size=1, max_size=5
    ),
    st.lists(st.lists(csv_cells, max_size=6), max_size=5),
    st.sampled_from(["", "# layout: demo-19\n", "# robots: 7\n", "# robots: x\n"]),
)


def _targets_case(capsys, tmp, kind, payload, command):
    path = _write(tmp, ".csv" if kind == "csv" else ".json", payload)
    argv = {
        "check": ["targets", "check", "demo-19", path, "--json"],
        "run": ["run", "demo-19", "--targets", path, "--max-steps", "3", "--json"],
    }[command]
    rc, out, err = _check(capsys, argv, [path])
    if rc == 2:  # one line, naming the file it could not use
        assert err.strip().count("\n") == 0 and str(path) in err, (payload, err)
    elif command == "check":  # every record of the file is counted, usable or not
        want = _records(kind, payload)
        assert want is None or json.loads(out)["given"] == want, (payload, out)


def _records(kind: str, payload) -> int | None:
    """Records in a targets payload, read independently of the toolkit's reader."""
    if kind == "csv":
        lines = [ln for ln in payload.splitlines() if ln.strip() and not ln.startswith("#")]
        return max(len(lines) - 1, 0)
    try:
        doc = json.loads(payload)
    except (ValueError, UnicodeDecodeError):
        return None
    items = doc.get("targets") if isinstance(doc, dict) else doc
    return len(items) if isinstance(items, list) else None


def _targets_payloads(targets_doc):
    return st.one_of(
        st.tuples(st.just("json"), mutated(targets_doc).map(lambda d: json.dumps(d))),
        st.tuples(st.just("csv"), csv_text),
        st.tuples(st.just("json"), st.binary(max_size=40)),
    )


@SHORT
@given(data=st.data(), command=st.sampled_from(["check", "run"]))
def test_fuzz_targets(capsys, tmp, targets_doc, data, command):
    kind, payload = data.draw(_targets_payloads(targets_doc))
    _targets_case(capsys, tmp, kind, payload, command)


@pytest.mark.slow
@LONG
@given(data=st.data(), command=st.sampled_from(["check", "run"]))
def test_fuzz_targets_long(capsys, tmp, targets_doc, data, command):
    kind, payload = data.draw(_targets_payloads(targets_doc))
    _targets_case(capsys, tmp, kind, payload, command)


# -- argument lists --------------------------------------------------------------
numbers = st.one_of(
    st.integers(-3, 3).map(str),
    st.sampled_from(["nan", "inf", "-inf", "1e400", "0", "-0.5", "abc", "", "3.5", "1e-9"]),
)


@st.composite
def argv_lists(draw, tmp, layout_file):
    """An argument list of some subcommand, with odd values and output paths."""
    outs = [
        str(tmp / "o.h5"),
        str(tmp / "o.png"),
        str(tmp / "o.xyz"),
        str(tmp / "missing" / "o.h5"),
        str(tmp / "o.json"),
        str(tmp / "o.csv"),
        layout_file,
        str(tmp),
    ]
    out = st.sampled_from(outs)
    cmd = draw(st.sampled_from(["run", "hex", "targets", "batch", "report"]))
    if cmd == "run":
        argv = ["run", draw(st.sampled_from(["demo-19", layout_file, "nope", "x.json"]))]
        for opt in draw(
            st.lists(
                st.sampled_from(
                    [
                        "--seed",
                        "--speed",
                        "--step",
                        "--buffer",
                        "--association",
                        "--out",
                        "--plot",
                        "--set",
                        "--direction",
                        "--method",
                    ]
                ),
                max_size=4,
            )
        ):
            if opt in ("--out", "--plot"):
                val = draw(out)
            elif opt == "--set":
                val = draw(
                    st.sampled_from(
                        ["retries=0", "max_steps=-1", "x=1", "seed=3", "=", "lambda1=nan"]
                    )
                )
            elif opt in ("--direction", "--method", "--association"):
                val = draw(
                    st.sampled_from(
                        ["reverse", "forward", "mnf", "dnf", "total", "none", "3", "-2", "q"]
                    )
                )
            else:
                val = draw(numbers)
            argv += [opt, val]
        argv += ["--max-steps", "3"]
    elif cmd == "hex":
        # layout hex replaces an existing layout file by design: not onto the shared input
        argv = ["layout", "hex", "-o", draw(st.sampled_from(outs[:-2] + outs[-1:]))]
        argv += draw(
            st.sampled_from(
                [
                    ["--rings", draw(st.sampled_from(["0", "1", "2", "-1", "x"]))],
                    ["--diameter", draw(st.sampled_from(["50", "0", "-5", "nan", "inf"]))],
                ]
            )
        )
        for opt in draw(
            st.lists(
                st.sampled_from(
                    [
                        "--pitch",
                        "--rotation",
                        "--alpha-len",
                        "--beta-len",
                        "--fiducial-every",
                        "--outer-fiducials",
                        "--clip-radius",
                    ]
                ),
                max_size=3,
            )
        ):
            argv += [opt, draw(numbers)]
        if draw(st.booleans()):
            argv += ["--beta-collision", draw(numbers), draw(numbers), draw(numbers)]
    elif cmd == "targets":
        argv = ["targets", draw(st.sampled_from(["random", "check"])), layout_file]
        if argv[1] == "random":
            argv += ["-o", draw(out), "--seed", draw(numbers), "--fraction", draw(numbers)]
        else:
            argv += [draw(st.sampled_from([layout_file, str(tmp / "none.json")]))]
    elif cmd == "batch":
        argv = ["batch", draw(st.sampled_from(["demo-19", layout_file])), "--out", draw(out)]
        argv += ["--seed", draw(numbers)]
        if draw(st.booleans()):
            argv += [
                "--sweep",
                draw(st.sampled_from(["max_steps=3,4", "buffer_mm=0,-1", "a=1", "max_steps="])),
            ]
        argv += [
            "--fields",
            draw(st.sampled_from(["1", "0", "-1", "x"])),
            "--workers",
            "1",
            "--set",
            "max_steps=3",
            "--quiet",
        ]
    else:
        argv = [
            "report",
            draw(st.sampled_from([layout_file, str(tmp / "none.h5")])),
            "-o",
            draw(out),
        ]
    return argv


@pytest.fixture(scope="module")
def layout_file(tmp):
    path = tmp / "layout.json"
    path.write_text(json.dumps(BASE_LAYOUT))
    return str(path)


def _argv_case(capsys, layout_file, argv):
    _check(capsys, argv, [layout_file])


@SHORT
@given(data=st.data())
def test_fuzz_arguments(capsys, tmp, layout_file, data):
    _argv_case(capsys, layout_file, data.draw(argv_lists(tmp, layout_file)))


@pytest.mark.slow
@LONG
@given(data=st.data())
def test_fuzz_arguments_long(capsys, tmp, layout_file, data):
    _argv_case(capsys, layout_file, data.draw(argv_lists(tmp, layout_file)))


# -- a few as subprocesses (the real entry point, real stderr) ---------------------
@settings(max_examples=3, deadline=None)
@given(
    payload=st.one_of(
        st.binary(min_size=1, max_size=30),
        mutated(BASE_LAYOUT).map(lambda d: json.dumps(d).encode()),
    )
)
def test_fuzz_subprocess(tmp_path_factory, payload):
    tmp = tmp_path_factory.mktemp("sub")
    path = tmp / "l.json"
    path.write_bytes(payload)
    before = digest(path)
    proc = run_cli("run", path, "--max-steps", "3", "--out", path, timeout=120)
    assert proc.returncode == 2, proc.stderr  # --out onto the input: always refused
    assert "Traceback" not in proc.stderr
    assert digest(path) == before
