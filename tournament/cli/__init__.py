"""The ``tournament`` command: one module per command or group of commands, each holding its
parsers beside their handlers (``register(sub)`` adds them). A module imports at its top only
what its parsers need (argparse and light modules); its handlers import the rest, so that
``--help`` and ``--version`` answer at once."""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import sys
from collections.abc import Sequence

from tournament import __version__
from tournament.errors import ToolError, TournamentError

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import NoReturn

    from rich.console import Console

COMMANDS = {
    "play": ("play", "plan"),
    "run": ("run",),
    "runs": ("matches", "delete", "runs", "show", "compare", "export"),
    "league": ("league",),
    "reports": ("report", "reproduce", "bench", "replay", "view", "serve"),
    "listing": ("arena", "arenas", "strategies", "predictors"),
    "predict": ("predict",),
    "check": ("check",),
}
"""The modules of the commands (``tournament.cli.MODULE``), each with the commands its
``register`` adds, in the order ``--help`` lists them: a command imports its own module
only (a test keeps this table true)."""
_MODULE_OF = {name: module for module, names in COMMANDS.items() for name in names}
PIPED_WIDTH = 120
"""Columns of output to a file or a pipe (a terminal's own width, or ``$COLUMNS``, else):
wide enough that tables and lines are not folded at 80 for a reader with a wider window."""


class Parser(argparse.ArgumentParser):
    """argparse's parser, whose refusal of a command's arguments shows that command's usage
    in one line where it is long (``--help`` shows it all): the error is what to read."""

    def error(self, message: str) -> NoReturn:
        """Print the usage (short) and the error; exit 2."""
        usage = self.format_usage()
        if usage.count("\n") > USAGE_LINES:
            usage = f"usage: {self.prog} [options] ...  ({self.prog} --help lists them)\n"
        self._print_message(usage, sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


USAGE_LINES = 4
"""Lines of usage a refusal shows in full; a longer usage is shown as one line."""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of every subcommand, or only of the module that holds
    ``command`` (its commands' parsing and help are the same either way), or of none for
    ``--version``."""
    parser = Parser(
        prog="tournament",
        description="RoboFlag strategy tournaments: LP path planning with adversaries.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    if command == "--version":  # answered before any command is read
        return parser
    held = _MODULE_OF.get(command or "")
    for module in [held] if held else COMMANDS:
        importlib.import_module(f"tournament.cli.{module}").register(sub)
    return parser


def _unknown_command(parser: argparse.ArgumentParser, command: str) -> None:
    """Refuse a command the tool has not, with the nearest it has."""
    from tournament.text import did_you_mean  # here: only a misspelt command needs it

    parser.error(f"argument COMMAND: invalid choice: {command!r}"
                 f"{did_you_mean(command, list(_MODULE_OF))}; choose from "
                 f"{', '.join(_MODULE_OF)}")


def _unrecognized(parser: argparse.ArgumentParser, command: str, extra: list[str]) -> None:
    """Refuse arguments the command does not take, with its own usage and, for a misspelt
    option, the nearest it has (argparse would show the top level's usage)."""
    from tournament.text import did_you_mean  # here: only a mistake needs it

    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    own = sub.choices[command]
    options = [o for a in own._actions for o in a.option_strings]
    hint = next((h for o in extra if o.startswith("-") and o != "--"
                 and o.partition("=")[0] not in options  # given after "--": not read as one
                 and (h := did_you_mean(o.partition("=")[0], options))), "")
    own.error(f"unrecognized arguments: {' '.join(extra)}{hint}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tournament`` command; returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(argv[0] if argv else None)
    if not argv:  # the bare command: what it can do
        parser.print_help()
        return 0
    if not argv[0].startswith("-") and argv[0] not in _MODULE_OF:
        _unknown_command(parser, argv[0])
    args, extra = parser.parse_known_args(argv)
    if extra:
        _unrecognized(parser, args.command, extra)
    # Imported once the arguments are read: --help and --version stay fast.
    import contextlib

    from tournament.cli.common import deferred_console

    # Rich is loaded at the first output: ``play`` loads it while its match is played
    console = deferred_console(width=None if sys.stdout.isatty() or "COLUMNS" in os.environ
                               else PIPED_WIDTH)
    errors = deferred_console(stderr=True)
    guard: contextlib.AbstractContextManager[None] = contextlib.nullcontext()
    if getattr(args, "plays", True):  # SIGTERM stops a command that plays as Ctrl-C does
        # here, not at the top: --help stays fast
        from tournament.play.seats import sigterm_as_interrupt

        guard = sigterm_as_interrupt()
    try:
        with guard:
            return args.run(args, console)
    except TournamentError as exc:
        _say(errors, str(exc))
        return 2
    except BrokenPipeError as exc:
        return _broken_pipe(errors, exc)
    except OSError as exc:  # a file the command was told to write or read
        _say(errors, (f"{exc.filename}: " if exc.filename else "") + (exc.strerror or str(exc)))
        return 2
    except ToolError as exc:
        _say(errors, str(exc), "the tool failed")
        return 1
    except KeyboardInterrupt:
        word, code = _stopped_by()
        errors.print(word)
        return code
    except Exception as exc:  # the database failed under us (damaged, locked, full)?
        # only a command that opened a database has loaded sqlite3 (``play`` has not)
        sqlite3 = sys.modules.get("sqlite3")
        if sqlite3 is None or not isinstance(exc, sqlite3.Error):
            raise
        # here: only a failed database needs them
        from pathlib import Path

        from tournament.runs.store import store_error

        _say(errors, str(store_error(Path(getattr(args, "db", "the database")), exc)))
        return 2


def entry() -> int:
    """The ``tournament`` script: ``main``, after which the objects still held are freed at
    exit without the garbage collector's passes over them (numpy's, scipy's and Rich's: tens
    of milliseconds of every command that loads them)."""
    try:
        return main()
    except KeyboardInterrupt:  # a Ctrl-C while the tool loads, before a command began
        print("interrupted", file=sys.stderr)
        return 130
    finally:
        gc.freeze()


def _broken_pipe(errors: Console, exc: BrokenPipeError) -> int:
    """Exit code 1, quietly, where standard output's reader went away (``| head``); else
    (a worker's or a child's pipe) the error, exit code 2."""
    if not _stdout_gone():
        _say(errors, str(exc.strerror or exc))
        return 2
    _unpiped()
    return 1


def _stdout_gone() -> bool:
    """Whether standard output is a pipe whose reader has gone (poll reports an error)."""
    import select

    try:
        fd = sys.stdout.fileno()
    except (OSError, ValueError):  # not a file (captured, replaced)
        return False
    if not hasattr(select, "poll"):
        return True
    poller = select.poll()
    poller.register(fd, select.POLLOUT)
    return any(events & select.POLLERR for _, events in poller.poll(0))


def _unpiped() -> None:
    """Point standard output at /dev/null, so that nothing written to the closed pipe is
    flushed at exit (Python would report the broken pipe again)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def _say(errors: Console, text: str, label: str = "error") -> None:
    """One line of ``label: text`` in bold red on standard error, the text never read as
    markup, its control characters replaced (it may quote a plugin's)."""
    from rich.markup import escape  # here: only a command that fails prints one

    from tournament.text import clean

    errors.print(f"[bold red]{label}:[/bold red] {escape(clean(text, len(text) + 1))}",
                 highlight=False, soft_wrap=True)


def _stopped_by() -> tuple[str, int]:
    """``seats.stopped_by``, or Ctrl-C's where nothing loaded seats (a command that only reads
    a database: only Ctrl-C interrupts it)."""
    import sys

    seats = sys.modules.get("tournament.play.seats")
    return seats.stopped_by() if seats is not None else ("interrupted", 130)
