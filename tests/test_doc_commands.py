"""Every shell block of README.md and docs/*.md runs (or is marked illustrative).

A fenced block tagged ``bash``, ``sh``, ``shell`` or ``console`` is executed with
``bash -e -o pipefail`` in a temporary directory, one directory per page, the blocks
of a page in order (so files made by an earlier block are there for a later one).
The directory starts with copies of ``layouts/``, ``scripts/`` and ``tests/data/``, so
repo-relative paths in the docs work; ``astrobot-mnf`` and ``python`` are this interpreter's. In a
``console`` block only the ``$ ``-prefixed lines are commands (the rest is output).

A block that cannot run here (an install from the package index, a Dask cluster, an
optional dependency, hours of compute) carries the marker line
``<!-- illustrative -->`` (optionally ``<!-- illustrative: why -->``) right before
its fence, and is only checked to be marked. Blocks without a tag that start with a
command must be tagged (``bash`` to run, ``text`` for a synopsis or output).
Python ``>>>`` examples are doctests: ``tests/test_docs_python.py``.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
SHELL_TAGS = {"bash", "sh", "shell", "console"}
MARKER = re.compile(r"^\s*<!--\s*illustrative\b.*-->\s*$")
FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*([\w+-]*)")
COMMAND_START = re.compile(r"^(\$ |astrobot-mnf(\s|$)|python3?\s|pip\s|\.venv/|for |cd )")
BLOCK_TIMEOUT_S = 300


@dataclass
class Block:
    """One fenced block of a page."""

    page: Path
    line: int  # 1-based line of the opening fence
    tag: str
    text: str
    illustrative: bool

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(REPO)}:{self.line}"

    def steps(self) -> list[tuple[str, str | None]]:
        """``(shell text, expected error line or None)`` to run, in order.

        A ``bash``/``sh``/``shell`` block is one step. In a ``console`` block each
        ``$ `` line is a step; when the output shown under it has an
        ``astrobot-mnf: error:`` line, the command must fail with that line on stderr.
        """
        if self.tag != "console":
            return [(self.text, None)]
        out: list[tuple[str, str | None]] = []
        for ln in self.text.splitlines():
            if ln.startswith("$ "):
                out.append((ln[2:], None))
            elif out and out[-1][1] is None and ln.startswith("astrobot-mnf: error:"):
                out[-1] = (out[-1][0], ln.strip())
        return out


def blocks(page: Path) -> list[Block]:
    """Every fenced block of ``page``, with its tag and whether it is marked."""
    lines = page.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, j = m.group(2), i + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            j += 1
        prev = next((lines[k] for k in range(i - 1, -1, -1) if lines[k].strip()), "")
        body = "\n".join(ln[len(m.group(1)) :] for ln in lines[i + 1 : j])
        out.append(Block(page, i + 1, m.group(3).lower(), body, bool(MARKER.match(prev))))
        i = j + 1
    return out


def _runnable(page: Path) -> list[Block]:
    return [b for b in blocks(page) if b.tag in SHELL_TAGS and not b.illustrative]


def test_the_parser_sees_tags_markers_and_console_prompts(tmp_path):
    page = tmp_path / "p.md"
    page.write_text(
        "x\n\n```bash\necho a\n```\n\n<!-- illustrative: needs a cluster -->\n"
        "```sh\nexit 1\n```\n  ```console\n  $ echo b\n  b\n  $ false\n  astrobot-mnf: error: no\n"
        "  ```\n```\nplain\n```\n"
    )
    got = [(b.line, b.tag, b.illustrative, b.steps()) for b in blocks(page)]
    assert got == [
        (3, "bash", False, [("echo a", None)]),
        (8, "sh", True, [("exit 1", None)]),
        (11, "console", False, [("echo b", None), ("false", "astrobot-mnf: error: no")]),
        (17, "", False, [("plain", None)]),
    ]


def test_untagged_blocks_are_not_commands():
    bad = [
        b.where
        for p in PAGES
        for b in blocks(p)
        if not b.tag
        and not b.illustrative
        and any(COMMAND_START.match(ln) for ln in b.text.splitlines()[:1])
    ]
    assert not bad, (
        f"untagged blocks that start with a command: {bad}; tag them bash (run by this "
        "test) or text (a synopsis or output), or mark them <!-- illustrative -->"
    )


def _env(tmp: Path) -> dict:
    env = dict(os.environ)
    bindir = str(Path(sys.executable).parent)
    env["PATH"] = bindir + os.pathsep + env.get("PATH", "")
    env["MPLBACKEND"] = "Agg"
    env["HOME"] = str(tmp)  # nothing the docs run writes outside the temporary directory
    env.pop("PYTHONPATH", None)
    return env


def _workdir(tmp: Path) -> Path:
    work = tmp / "work"
    work.mkdir()
    for name in ("layouts", "scripts", "tests/data"):
        shutil.copytree(REPO / name, work / name)
    return work


PAGES_WITH_COMMANDS = [p for p in PAGES if _runnable(p)]


def _run_step(b: Block, text: str, error: str | None, work: Path, env: dict) -> None:
    proc = subprocess.run(
        ["bash", "-e", "-o", "pipefail", "-c", text],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=BLOCK_TIMEOUT_S,
    )
    report = (
        f"{b.where}: exit {proc.returncode}\n--- commands ---\n{text}\n"
        f"--- stderr (tail) ---\n{proc.stderr[-2000:]}\n--- stdout (tail) ---\n"
        f"{proc.stdout[-1000:]}"
    )
    if error is None:
        assert proc.returncode == 0, report
    else:  # the page shows this command failing: it must still fail, with that message
        assert proc.returncode != 0 and error in proc.stderr, f"expected {error!r}\n{report}"


@pytest.mark.parametrize("page", PAGES_WITH_COMMANDS, ids=lambda p: p.name)
def test_shell_blocks_run(page, tmp_path):
    work, env = _workdir(tmp_path), _env(tmp_path)
    for b in _runnable(page):
        for text, error in b.steps():
            _run_step(b, text, error, work, env)


def test_every_page_is_seen():
    assert (REPO / "README.md") in PAGES_WITH_COMMANDS  # the quick start runs
    assert len(PAGES) > 5


def test_package_metadata_licence_and_py_typed():
    import tomllib

    meta = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    # no [project.urls] until the project has a public address: none is invented
    assert meta["license"] == {"text": "BSD-3-Clause"} and "urls" not in meta
    licence = (REPO / "LICENSE").read_text()
    assert "BSD 3-Clause License" in licence and "sdss-kaiju 1.4.1" in licence
    assert (REPO / "layouts" / "sdss-v-wok.LICENSE.txt").is_file()
    assert (REPO / "astrobot_mnf" / "py.typed").is_file()  # shipped: the wheel takes the package
