"""Entry point of the ``astrobot-mnf`` command.

Each subcommand lives in its own module under ``astrobot_mnf.cli`` exposing
``register(subparsers)``, which adds its parser and sets ``func`` — a callable
taking the parsed namespace and returning the exit code. A first argument that
is not a subcommand name but a layout (``astrobot-mnf LAYOUT.json``, a bundled
layout's name) or an option means ``run``; any other word is an unknown command.
``-v/--verbose`` and ``-q/--quiet`` go before the command or after it.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import importlib.util
import re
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
#: Commands of this module itself (no module of their own), listed after the others.
BUILTIN_COMMANDS = {"version": "show the version and exit (the same as --version)"}
EXIT_BAD_INPUT = 2
#: The options of the whole command line, accepted before the command too.
_GLOBAL_OPTION = re.compile(r"-[vq]+|--verbose|--quiet")


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors as one line on stderr and exit code 2."""

    def error(self, message):
        sys.stderr.write(f"astrobot-mnf: error: {message} (see {self.prog} --help)\n")
        raise SystemExit(EXIT_BAD_INPUT)


def _print_version() -> None:
    # reads the installed version only when asked (importlib.metadata costs 40 ms to
    # import, a tenth of a run's start)
    import astrobot_mnf

    sys.stdout.write(f"astrobot-mnf {astrobot_mnf.__version__}\n")


class _Version(argparse.Action):
    """``--version``: print the version and exit."""

    def __init__(
        self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None
    ):
        super().__init__(option_strings, dest, nargs=0, default=default, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        _print_version()
        parser.exit()


def _version(args: argparse.Namespace) -> int:
    _print_version()
    return 0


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
    # their own names: a subcommand's defaults would overwrite the same ones
    _add_verbosity(parser, dest_prefix="top_")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in available_commands():
        if command is None or name == command:
            importlib.import_module(command_module(name)).register(sub)
            for leaf in _leaves(sub.choices[name]):
                _add_verbosity(leaf)
                _show_defaults(leaf)
        else:
            sub.add_parser(name, help=COMMANDS[name], add_help=False)
    for name, text in BUILTIN_COMMANDS.items():
        builtin = sub.add_parser(name, help=text, description=text[:1].upper() + text[1:] + ".")
        builtin.set_defaults(func=_version)
        _add_verbosity(builtin)
    return parser


def _leaves(parser: argparse.ArgumentParser) -> list[argparse.ArgumentParser]:
    """The parsers under ``parser`` that take options (``layout hex``, not ``layout``)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return [parser]
    return [leaf for child in subs[0].choices.values() for leaf in _leaves(child)]


def _add_verbosity(parser: argparse.ArgumentParser, dest_prefix: str = "") -> None:
    """Add ``-v/--verbose`` and ``-q/--quiet`` to ``parser`` (every leaf command has them).

    ``dest_prefix`` names the destinations: the top-level parser's are ``top_verbose``
    and ``top_quiet``, which :func:`main` adds to the command's ``verbose`` and ``quiet``.
    """
    have = parser._option_string_actions
    if "-v" not in have:
        parser.add_argument(
            "-v",
            "--verbose",
            dest=f"{dest_prefix}verbose",
            action="count",
            default=0,
            help="progress on stderr: every stage line at once (-vv: debug records too: versions, "
            "kernels, the duration of each stage)",
        )
    quiet = [f for f in ("-q", "--quiet") if f not in have]
    if quiet:
        parser.add_argument(
            *quiet,
            dest=f"{dest_prefix}quiet",
            action="store_true",
            help="no progress lines on stderr",
        )


def _show_defaults(parser: argparse.ArgumentParser) -> None:
    """Every option of ``parser`` that takes a value and has a number or a word as its
    default shows it in ``--help`` (flags and counters, such as ``-v``, show none)."""
    for action in parser._actions:
        value = action.default
        shown = isinstance(value, int | float | str) and not isinstance(value, bool)
        shown = shown and value not in ("", argparse.SUPPRESS) and action.nargs != 0
        text = action.help
        if action.option_strings and shown and text and text != argparse.SUPPRESS:
            if "default" not in text:
                action.help = text + " (default: %(default)s)"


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
    """``argv`` with the implicit ``run`` made explicit; an unknown command is a usage error."""
    start = 0
    while start < len(argv) and _GLOBAL_OPTION.fullmatch(argv[start]):
        start += 1
    head, rest = argv[:start], argv[start:]
    if not rest:
        return [*head, "run"]
    first = rest[0]
    if first in commands or first in ("-h", "--help", "--version"):
        return argv
    if not first.startswith("-") and not _is_layout(first):
        build_parser("").error(_unknown_command(first, commands))
    return [*head, "run", *rest]


def _is_layout(word: str) -> bool:
    """Whether ``run`` would read ``word`` as a layout: a path, or a bundled layout's name."""
    from astrobot_mnf.layout.presets import resolve_layout_path

    try:
        resolve_layout_path(word)
    except InputError:
        return False
    return True


def _unknown_command(word: str, commands: list[str]) -> str:
    """The message for a first argument that is neither a command nor a layout."""
    from astrobot_mnf.layout.presets import bundled_layouts

    try:
        layouts = bundled_layouts()
    except InputError:  # a broken installation: the commands alone
        layouts = []
    close = difflib.get_close_matches(word, commands + layouts, n=1)
    if close and close[0] in commands:
        return f"unknown command {word!r} (did you mean {close[0]!r}?)"
    if close:
        return f"unknown command or layout {word!r} (did you mean {close[0]!r}?)"
    return (
        f"unknown command or layout {word!r} (commands: {', '.join(commands)}; "
        f"a layout is a .json file or a bundled name: {', '.join(layouts)})"
    )


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    limit_threads()  # before any subcommand imports numpy (its BLAS reads them once)
    argv = list(sys.argv[1:] if argv is None else argv)
    commands = [*available_commands(), *BUILTIN_COMMANDS]
    argv = _normalise(argv, commands)
    command = next((a for a in argv if not a.startswith("-")), "")
    parser = build_parser(command if command in COMMANDS else "")
    args = parser.parse_args(argv)
    # -v/-q before the command count as if given after it
    args.quiet = args.top_quiet or getattr(args, "quiet", False)
    args.verbose = args.top_verbose + getattr(args, "verbose", 0)
    from astrobot_mnf import progress

    progress.set_verbosity(-1 if args.quiet else args.verbose)
    # stage lines of long work, for every command, and a line at least every 10 s
    progress.configure_stderr(command=_command_name(args))
    _debug_context(argv)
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
        progress.set_verbosity(0)  # an in-process caller's later work: the default again


def _command_name(args: argparse.Namespace) -> str:
    """The words naming the command being run (``paper table1``, ``layout import sdss-v``)."""
    words = [args.command or "run"]
    for dest in ("layout_command", "import_kind", "paper_command", "targets_command"):
        if getattr(args, dest, None):
            words.append(getattr(args, dest))
    return " ".join(words)


def _debug_context(argv: list[str]) -> None:
    """``-vv``: debug records of the version, the arguments and the kernel choice."""
    import logging

    log = logging.getLogger("astrobot_mnf")
    if not log.isEnabledFor(logging.DEBUG):
        return
    import os
    import platform

    import astrobot_mnf

    log.debug(
        "astrobot-mnf %s, Python %s on %s, arguments %s",
        astrobot_mnf.__version__,
        platform.python_version(),
        sys.platform,
        " ".join(argv),
    )
    log.debug(
        "ASTROBOT_MNF_KERNEL=%s, ASTROBOT_MNF_CACHE_DIR=%s",
        os.environ.get("ASTROBOT_MNF_KERNEL", "(unset: auto)"),
        os.environ.get("ASTROBOT_MNF_CACHE_DIR", "(unset: the user cache)"),
    )


if __name__ == "__main__":
    sys.exit(main())
