"""Helpers of the hardening and fuzz tests (no tests in this module)."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from astrobot_mnf.cli.main import main

REPO = Path(__file__).resolve().parent.parent


def cli(capsys, *argv) -> tuple[int, str, str]:
    """Run the command line in this process; returns (exit code, stdout, stderr)."""
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse usage errors and --help
        rc = exc.code if isinstance(exc.code, int) else 2
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(rc: int, err: str, *needles: str) -> None:
    """Exit 2, exactly one line on stderr (an error), containing every needle."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, err
    assert "Traceback" not in err
    assert len(lines) == 1, err
    assert lines[0].startswith("astrobot-mnf: error: "), err
    for n in needles:
        assert n in lines[0], (n, lines[0])


def digest(path) -> str:
    """SHA-256 of a file (to prove an input was not touched)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def default_sigint() -> None:
    """``preexec_fn`` giving the child Python's own Ctrl-C handling.

    A command started in the background of a non-interactive shell (a CI runner's
    ``cmd &``) inherits SIGINT ignored, and Python keeps an ignored SIGINT ignored:
    a test that sends SIGINT must not depend on how the suite itself was started.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def popen_cli(args, cwd=None, env=None, script=None, stderr=None):
    """Start the CLI (or a ``-c`` script) in its own session (process group)."""
    cmd = [sys.executable, "-c", script, *map(str, args)] if script else None
    cmd = cmd or [sys.executable, "-m", "astrobot_mnf.cli.main", *map(str, args)]
    return subprocess.Popen(
        cmd,
        cwd=cwd or REPO,
        env={**os.environ, **(env or {})},
        start_new_session=True,
        preexec_fn=default_sigint,
        stdout=subprocess.DEVNULL,
        stderr=stderr,
    )


def group_members(pgid: int) -> list[int]:
    """Pids of process group ``pgid`` that still run (zombies, already dead, not counted)."""
    r = subprocess.run(["ps", "-o", "pid=,stat=", "-g", str(pgid)], capture_output=True, text=True)
    rows = [ln.split() for ln in r.stdout.splitlines() if ln.strip()]
    return [int(p) for p, st in rows if not st.startswith("Z")]


def wait_no_survivors(pgid: int, timeout: float = 5.0) -> list[int]:
    """Wait up to ``timeout`` s for the group to empty; kill and return any survivors."""
    deadline = time.monotonic() + timeout
    while True:
        left = group_members(pgid)
        if not left or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    if left:
        try:
            os.killpg(pgid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return left


#: A -c script: the ``batch`` command line with the fast stand-in solver.
FAKE_BATCH = (
    "import dataclasses, sys\n"
    "import astrobot_mnf.cli.batch_cmd as bc\n"
    "orig = bc.spec_from_args\n"
    "fake = 'tests.test_batch_support'\n"
    "bc.spec_from_args = lambda a: dataclasses.replace(orig(a), solver=fake)\n"
    "from astrobot_mnf.cli.main import main\n"
    "sys.exit(main(sys.argv[1:]))\n"
)
