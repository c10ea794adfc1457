"""Entry point of the ``astrobot-mnf`` command.

Each subcommand lives in its own module under ``astrobot_mnf.cli`` exposing
``register(subparsers)``, which adds its parser and sets ``func`` — a callable
taking the parsed namespace and returning the exit code. A first argument that
is not a subcommand name (``astrobot-mnf LAYOUT.json``) means ``run``.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys

from astrobot_mnf.errors import InputError
from astrobot_mnf.threads import limit_threads

#: Subcommand modules, in the order ``--help`` lists them, with their one-line help.
#: Only the module of the command being run is imported (``--help`` imports none), so
#: a command pays for its own dependencies alone.
COMMANDS = {
    "run": "plan collision-free moves for one field (the main job)",
    "layout": "generate, inspect, import and export layouts",
    "targets": "make random target fields, check target files",
    "assign": "assign catalog targets to robots (ILP or greedy) and plan the assignment",
    "assign-batch": "assignment statistics over many random catalogs (density x method)",
    "batch": "plan many fields (random or given) and parameter sweeps",
    "report": "figures and summary of a batch file",
    "paper": "reproduce the seed paper's simulations",
    "build-kernels": "build the compiled kernels ahead of time (faster start, no numba)",
}
COMMAND_MODULES = tuple(COMMANDS)
EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line on stderr and exit code 2."""

    def error(self, message):
        sys.stderr.write(f"astrobot-mnf: error: {message} (see {self.prog} --help)\n")
        raise SystemExit(EXIT_BAD_INPUT)


class _Version(argparse.Action):
    """``--version``, reading the installed version only when asked (importlib.metadata
    costs 40 ms to import, a tenth of a run's start)."""

    def __init__(
        self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None
    ):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        import astrobot_mnf

        sys.stdout.write(f"astrobot-mnf {astrobot_mnf.__version__}\n")
        parser.exit()


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; ``command`` names the one subcommand whose module is loaded.

    The other subcommands are listed with their help line only. ``None`` loads all.
    """
    parser = _Parser(
        prog="astrobot-mnf",
        description="Coordinate robotic fiber positioners with meta navigation functions. "
        "'astrobot-mnf LAYOUT.json [options]' is short for 'astrobot-mnf run ...'.",
    )
    parser.add_argument("--version", action=_Version, help="show the version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in available_commands():
        if command is None or name == command:
            importlib.import_module(command_module(name)).register(sub)
            _add_verbosity(sub.choices[name])
        else:
            sub.add_parser(name, help=COMMANDS[name], add_help=False)
    return parser


def _add_verbosity(parser: argparse.ArgumentParser) -> None:
    """``-v/--verbose`` and ``-q/--quiet`` on every leaf command (``layout hex`` too)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if subs:
        for child in subs[0].choices.values():
            _add_verbosity(child)
        return
    have = parser._option_string_actions
    if "-v" not in have:
        parser.add_argument(
            "-v",
            "--verbose",
            action="count",
            default=0,
            help="progress on stderr: every stage line at once (-vv: debug records too)",
        )
    quiet = [f for f in ("-q", "--quiet") if f not in have]
    if quiet:
        parser.add_argument(
            *quiet, dest="quiet", action="store_true", help="no progress lines on stderr"
        )


def command_module(name: str) -> str:
    """The module of subcommand ``name`` (``assign-batch`` lives in ``assign_batch_cmd``)."""
    return f"astrobot_mnf.cli.{name.replace('-', '_')}_cmd"


def available_commands() -> list[str]:
    """Subcommand modules present in this installation."""
    return [
        name
        for name in COMMAND_MODULES
        if importlib.util.find_spec(command_module(name)) is not None
    ]


def _normalise(argv: list[str], commands: list[str]) -> list[str]:
    if not argv:
        return ["run"]
    first = argv[0]
    if first in commands or first in ("-h", "--help", "--version"):
        return argv
    return ["run", *argv]


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    limit_threads()  # before any subcommand imports numpy (its BLAS reads them once)
    argv = list(sys.argv[1:] if argv is None else argv)
    argv = _normalise(argv, available_commands())
    parser = build_parser(argv[0] if argv[0] in COMMANDS else "")
    args = parser.parse_args(argv)
    from astrobot_mnf import progress

    progress.set_verbosity(-1 if getattr(args, "quiet", False) else getattr(args, "verbose", 0))
    progress.configure_stderr()  # stage lines of long work, for every command
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        sys.stderr.write(f"astrobot-mnf: error: {exc}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("astrobot-mnf: interrupted\n")
        return 130
    except BrokenPipeError:
        return 0
    finally:
        progress.remove_stderr()


if __name__ == "__main__":
    sys.exit(main())
