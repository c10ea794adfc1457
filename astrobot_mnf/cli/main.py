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

from astrobot_mnf import __version__
from astrobot_mnf.errors import InputError

#: Subcommand modules, in the order ``--help`` lists them.
COMMAND_MODULES = ("run", "layout", "targets", "assign", "batch", "report", "paper")
EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line on stderr and exit code 2."""

    def error(self, message):
        sys.stderr.write(f"astrobot-mnf: error: {message} (see {self.prog} --help)\n")
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every available subcommand."""
    parser = _Parser(
        prog="astrobot-mnf",
        description="Coordinate robotic fiber positioners with meta navigation functions. "
        "'astrobot-mnf LAYOUT.json [options]' is short for 'astrobot-mnf run ...'.",
    )
    parser.add_argument("--version", action="version", version=f"astrobot-mnf {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in available_commands():
        importlib.import_module(f"astrobot_mnf.cli.{name}_cmd").register(sub)
    return parser


def available_commands() -> list[str]:
    """Subcommand modules present in this installation."""
    return [
        name
        for name in COMMAND_MODULES
        if importlib.util.find_spec(f"astrobot_mnf.cli.{name}_cmd") is not None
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
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(_normalise(argv, available_commands()))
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


if __name__ == "__main__":
    sys.exit(main())
