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
import math
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from astrobot_mnf.collision import CollisionModel
from astrobot_mnf.layout import layout_to_dict, preset_layout
from astrobot_mnf.targets import assign_targets, load_targets, random_targets
from tests.conftest import run_cli
from tests.fuzz_support import mutated
from tests.hardening_support import assert_one_line_error, cli, digest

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


def _write(tmp, suffix, text) -> str:
    path = tmp / f"case{next(_counter)}{suffix}"
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    return str(path)


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def demo_model():
    return CollisionModel(preset_layout("demo-19"))


@pytest.fixture(scope="module")
def targets_doc(demo_model):
    t = random_targets(demo_model, 0)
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


def _targets_case(capsys, tmp, kind, payload, command, model):
    path = _write(tmp, ".csv" if kind == "csv" else ".json", payload)
    argv = {
        "check": ["targets", "check", "demo-19", path, "--json"],
        "run": ["run", "demo-19", "--targets", path, "--max-steps", "3", "--json"],
    }[command]
    rc, out, err = _check(capsys, argv, [path])
    if rc == 2:  # one line, no traceback, naming the file it could not use
        assert_one_line_error(rc, err, str(path))
    verdict = _targets_verdict(kind, payload)
    if verdict is False:  # malformed, or made for another layout: always refused
        assert rc == 2, (payload, rc, out, err)
    elif verdict is True:  # well-formed and for demo-19: check reports it, run plans it
        if command == "check":
            assert rc == 0, (payload, err)
        else:  # unless no target of the file is usable (docs/formats.md: exit 2)
            usable = assign_targets(model, load_targets(path)).report()["usable"]
            assert rc == (0 if usable else 2), (payload, usable, rc, err)
    if rc == 0 and command == "check":  # every record of the file is counted, usable or not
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


# -- an independent reading of docs/formats.md ("Targets, JSON or CSV") ------------
# _targets_verdict says whether a payload is a well-formed targets file that may be used
# with demo-19 (True), one that must be refused with exit 2 (False: not UTF-8 or JSON,
# unknown keys or columns, non-numbers, NaN or infinite values, neither or both of the
# x, y / alpha, beta pairs, another layout's name or robot count), or None where the
# format leaves the case open (quoted CSV cells, exotic line breaks, Python-only number
# spellings such as "1_0", a version given as 1.0 or true, repeated CSV columns).
LAYOUT_NAME, LAYOUT_ROBOTS = "demo-19", 19
TARGET_KEYS = {"robot", "x", "y", "alpha", "beta", "fiber", "catalog_id"}
TOP_KEYS = {"format", "version", "units", "layout", "robots", "seed", "targets"}
UNITS = {"length": "mm", "angle": "deg"}
_INT = re.compile(r"[+-]?[0-9]+")
_FLOAT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")
_NONFINITE = re.compile(r"[+-]?(nan|inf|infinity)", re.IGNORECASE)
_LINE_BREAKS = "\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _finite_number(v) -> bool:
    if isinstance(v, bool) or not isinstance(v, int | float):
        return False
    try:
        # docs/formats.md: coordinates (mm) and angles (deg) within 1e6 in magnitude
        return math.isfinite(float(v)) and abs(float(v)) <= 1e6
    except OverflowError:  # an integer beyond every float: no usable coordinate
        return False


def _entry_verdict(e) -> bool:
    if not isinstance(e, dict) or set(e) - TARGET_KEYS:
        return False
    rid = e.get("robot")
    if not (_is_int(rid) and -(2**63) <= rid < 2**63):
        return False
    has_xy, has_ang = "x" in e or "y" in e, "alpha" in e or "beta" in e
    if has_xy == has_ang:
        return False
    pair = ("x", "y") if has_xy else ("alpha", "beta")
    if not all(_finite_number(e.get(k)) for k in pair):
        return False
    fiber = e.get("fiber", "")
    return isinstance(fiber, str) and fiber == fiber.strip()


def _json_verdict(payload) -> bool | None:
    raw = payload.encode() if isinstance(payload, str) else payload
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return False
    if not text.strip():
        return False

    def refuse(name):
        raise ValueError(name)

    try:
        doc = json.loads(text, parse_constant=refuse)
    except ValueError:  # not JSON, or NaN / Infinity
        return False
    if isinstance(doc, list):  # a bare list of entries
        doc = {"format": "astrobot-mnf-targets", "version": 1, "targets": doc}
    if not isinstance(doc, dict) or set(doc) - TOP_KEYS:
        return False
    if doc.get("format") != "astrobot-mnf-targets":
        return False
    version = doc.get("version")
    if not (_is_int(version) and version == 1):
        return None if version == 1 else False  # 1.0 and true: not said
    if doc.get("units", UNITS) != UNITS or not isinstance(doc.get("targets"), list):
        return False
    if not all(_entry_verdict(e) for e in doc["targets"]):
        return False
    seed, name, robots = doc.get("seed"), doc.get("layout", ""), doc.get("robots")
    if seed is not None and not _is_int(seed):
        return False
    if not isinstance(name, str) or (name and name != LAYOUT_NAME):
        return False
    return robots is None or (_is_int(robots) and robots == LAYOUT_ROBOTS)


def _csv_number(cell: str, integer: bool):
    """The cell's value, False when it is no number, None when the format does not say."""
    if (_INT if integer else _FLOAT).fullmatch(cell):
        return int(cell) if integer else float(cell)
    if not integer and _NONFINITE.fullmatch(cell):
        return float(cell)  # a number, but not a finite one: refused below
    try:
        int(cell) if integer else float(cell)
    except ValueError:
        return False
    return None


def _csv_verdict(text: str) -> bool | None:
    if '"' in text or any(ch in text for ch in _LINE_BREAKS):
        return None
    if not text.strip():
        return False
    header, rows, verdict = None, [], True
    for line in text.split("\n"):
        stripped = line.lstrip()
        meta = re.fullmatch(r"#+\s*(layout|robots)\s*:(.*)", stripped, re.DOTALL)
        if meta and meta[1] == "layout":
            verdict &= meta[2].strip() in ("", LAYOUT_NAME)
        elif meta:
            count = _csv_number(meta[2].strip(), integer=True)
            if count is None:
                return None
            verdict &= count is not False and count == LAYOUT_ROBOTS
        elif stripped.startswith("#") or not stripped:
            continue
        elif header is None:
            header = [c.strip() for c in line.split(",")]
        else:
            rows.append([c.strip() for c in line.split(",")])
    if not header or "robot" not in header or set(header) - TARGET_KEYS:
        return False
    if len(set(header)) < len(header):
        return None
    for cells in rows:
        if len(cells) > len(header):
            return False
        entry = {}
        for key, cell in zip(header, cells, strict=False):
            if not cell or key == "catalog_id":
                continue
            value = cell if key == "fiber" else _csv_number(cell, key == "robot")
            if value is None:
                return None
            if value is False:
                return False
            entry[key] = value
        if not _entry_verdict(entry):
            return False
    return bool(verdict)


def _targets_verdict(kind: str, payload) -> bool | None:
    return _csv_verdict(payload) if kind == "csv" else _json_verdict(payload)


@st.composite
def csv_files(draw, entries):
    """A CSV of real targets, for demo-19 or another layout, perhaps with one bad cell."""
    meta = draw(st.sampled_from(["", "# layout: demo-19\n", "# robots: 19\n", "# robots: 7\n"]))
    rows = draw(st.lists(st.sampled_from(entries), min_size=1, max_size=5, unique_by=_robot))
    cells = [[str(r["robot"]), repr(r["x"]), repr(r["y"])] for r in rows]
    if draw(st.booleans()):  # one documented defect (or a harmless change: "1.5" as x)
        row, col = draw(st.integers(0, len(cells) - 1)), draw(st.integers(0, 2))
        cells[row][col] = draw(st.sampled_from(["nan", "inf", "-inf", "1e400", "abc", "1.5", ""]))
    return meta + "robot,x,y\n" + "".join(",".join(c) + "\n" for c in cells)


def _robot(entry):
    return entry["robot"]


#: One change of one target entry (or of the document): documented defects, and two
#: changes that keep the file valid ("unnamed", "angles").
DEFECTS = (
    "nan", "infinite", "string", "bool", "null", "half", "both", "unknown-key",
    "float-robot", "other-layout", "other-count", "unnamed", "angles",
)  # fmt: skip


def _apply_defect(name: str, doc: dict, e: dict) -> None:
    if name in ("nan", "infinite", "string", "bool", "null"):
        value = {"nan": math.nan, "infinite": math.inf, "string": "1.0", "bool": True}
        e["x" if "x" in e else "alpha"] = value.get(name)
    elif name == "half":
        e.pop("y" if "x" in e else "beta", None)
    elif name == "both":
        e.update(x=1.0, y=2.0, alpha=10.0, beta=170.0)
    elif name == "unknown-key":
        e["z"] = 1
    elif name == "float-robot":
        e["robot"] += 0.5
    elif name == "other-layout":
        doc["layout"] = "sdss-v-like"
    elif name == "other-count":
        doc["robots"] = 7
    elif name == "unnamed":
        doc.pop("layout", None)
        doc.pop("robots", None)
    else:  # "angles": the same robot, its target given as joint angles
        e.pop("x", None)
        e.pop("y", None)
        e.update(alpha=10.0, beta=170.0)


@st.composite
def json_files(draw, targets_doc):
    """The valid targets document with up to two such changes."""
    doc = copy.deepcopy(targets_doc)
    entry = draw(st.sampled_from(doc["targets"]))
    for name in draw(st.lists(st.sampled_from(DEFECTS), max_size=2, unique=True)):
        _apply_defect(name, doc, entry)
    return json.dumps(doc)  # NaN and Infinity as their (refused) literals


def _targets_payloads(targets_doc):
    return st.one_of(
        st.tuples(st.just("json"), mutated(targets_doc).map(lambda d: json.dumps(d))),
        st.tuples(st.just("json"), json_files(targets_doc)),
        st.tuples(st.just("csv"), csv_text),
        st.tuples(st.just("csv"), csv_files(targets_doc["targets"])),
        st.tuples(st.just("json"), st.binary(max_size=40)),
    )


def test_targets_verdict_reads_the_documented_format(targets_doc):
    """The oracle of the fuzz: the documented cases, both ways."""
    doc = json.dumps(targets_doc)
    assert _json_verdict(doc) is True and _json_verdict(json.dumps(targets_doc["targets"]))
    for bad in (
        b"\xff\xfe", b"", b"  ", b"{", b"NaN", b"[1]", b'{"targets": []}',
        doc.replace('"version": 1', '"version": 2'),
        doc.replace('"layout": "demo-19"', '"layout": "sdss-v-like"'),
        doc.replace('"robots": 19', '"robots": 7'),
        doc.replace('"robot": 0,', '"robot": 0.5,'),
        doc.replace('"robot": 0,', '"robot": 0, "alpha": 1, "beta": 2,'),
        doc.replace('"robot": 0,', '"robot": 0, "z": 1,'),
        json.dumps([{"robot": 0, "x": 1.0}]), '[{"robot": 0, "x": 1, "y": NaN}]',
    ):  # fmt: skip
        assert _json_verdict(bad) is False, bad
    assert _json_verdict(doc.replace('"version": 1', '"version": true')) is None
    assert _csv_verdict("# layout: demo-19\nrobot,x,y,alpha,beta\n0,1.5,-2,,\n1,,,10,170\n")
    assert _csv_verdict("robot,x,y\n\n# a comment\n3,1e-3,.5\n") is True
    for bad in (
        "", "# robots: 7\nrobot,x,y\n0,1,2", "# robots: x\nrobot,x,y\n", "# layout: other\nrobot",
        "x,y\n1,2", "robot,z\n0,1", "robot,x,y,\n0,1,2", "robot,x,y\n0,1,2,3",
        "robot,x,y\n0,nan,2", "robot,x,y\n0,1,", "robot,x,y\n0.0,1,2", "robot,x,y\n,1,2",
        "robot,x,y,alpha,beta\n0,1,2,3,4", "robot,x,y\n0,1,abc", "# only a comment\n",
    ):  # fmt: skip
        assert _csv_verdict(bad) is False, bad
    assert _csv_verdict('robot,x,y\n0,"1",2') is None and _csv_verdict("robot,x,y\n0,1_0,2") is None


@SHORT
@given(data=st.data(), command=st.sampled_from(["check", "run"]))
def test_fuzz_targets(capsys, tmp, targets_doc, demo_model, data, command):
    kind, payload = data.draw(_targets_payloads(targets_doc))
    _targets_case(capsys, tmp, kind, payload, command, demo_model)


@pytest.mark.slow
@LONG
@given(data=st.data(), command=st.sampled_from(["check", "run"]))
def test_fuzz_targets_long(capsys, tmp, targets_doc, demo_model, data, command):
    kind, payload = data.draw(_targets_payloads(targets_doc))
    _targets_case(capsys, tmp, kind, payload, command, demo_model)


# Found by reading the format independently (docs/formats.md): the toolkit's answers
# fall short of "a one-line message and exit code 2". strict: when one is fixed, its
# test passes and this mark must go.
def test_a_coordinate_beyond_every_float_is_refused_in_one_line(capsys, tmp):
    path = _write(tmp, ".json", '[{"robot": 0, "x": 1' + "0" * 400 + ', "y": 0}]')
    assert _json_verdict(Path(path).read_text()) is False
    rc, _, err = cli(capsys, "targets", "check", "demo-19", path, "--json")
    assert_one_line_error(rc, err, path)


def test_an_overflowing_coordinate_leaves_one_line_on_stderr(tmp_path):
    path = tmp_path / "t.json"
    path.write_text('[{"robot": 0, "x": 1e308, "y": 1e308}]')
    proc = run_cli("run", "demo-19", "--targets", path, "--max-steps", "3", timeout=120)
    assert_one_line_error(proc.returncode, proc.stderr, str(path))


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
                        ["retries=0", "max_steps=-1", "x=1", "seed=3", "=", "mnf.lambda1=nan"]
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
