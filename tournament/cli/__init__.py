"""The ``tournament`` command: one module per command or group of commands, each holding its
parsers beside their handlers (``register(sub)`` adds them). A module imports at its top only
what its parsers need (argparse and light modules); its handlers import the rest, so that
``--help`` and ``--version`` answer at once."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from tournament import __version__
from tournament.cli import check, league, listing, play, predict, reports, run, runs
from tournament.errors import ToolError, TournamentError

COMMANDS = (play, run, runs, league, reports, listing, predict, check)
"""The modules of the commands, in the order ``--help`` lists their commands."""
PIPED_WIDTH = 120
"""Columns of output to a file or a pipe (a terminal's own width, or ``$COLUMNS``, else):
wide enough that tables and lines are not folded at 80 for a reader with a wider window."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="tournament",
        description="RoboFlag strategy tournaments: LP path planning with adversaries.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for module in COMMANDS:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tournament`` command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    # Imported once the arguments are read: --help and --version stay fast.
    import contextlib
    import sqlite3
    from pathlib import Path

    from rich.console import Console
    from rich.markup import escape

    from tournament.runs.store import store_error

    console = Console(width=None if sys.stdout.isatty() or "COLUMNS" in os.environ
                      else PIPED_WIDTH)
    errors = Console(stderr=True)
    guard: contextlib.AbstractContextManager[None] = contextlib.nullcontext()
    if getattr(args, "plays", True):  # SIGTERM stops a command that plays as Ctrl-C does
        # here, not at the top: --help stays fast
        from tournament.play.seats import sigterm_as_interrupt

        guard = sigterm_as_interrupt()
    try:
        with guard:
            return args.run(args, console)
    except TournamentError as exc:
        errors.print(f"[bold red]error:[/bold red] {escape(str(exc))}", highlight=False,
                     soft_wrap=True)
        return 2
    except sqlite3.Error as exc:  # the database failed under us (damaged, locked, full)
        where = Path(getattr(args, "db", "the database"))
        errors.print(f"[bold red]error:[/bold red] {escape(str(store_error(where, exc)))}",
                     highlight=False, soft_wrap=True)
        return 2
    except OSError as exc:  # a file the command was told to write or read
        named = f"{exc.filename}: " if exc.filename else ""
        errors.print(f"[bold red]error:[/bold red] {escape(named + (exc.strerror or str(exc)))}",
                     highlight=False, soft_wrap=True)
        return 2
    except ToolError as exc:
        errors.print(f"[bold red]the tool failed:[/bold red] {escape(str(exc))}",
                     highlight=False, soft_wrap=True)
        return 1
    except KeyboardInterrupt:
        word, code = _stopped_by()
        errors.print(word)
        return code


def _stopped_by() -> tuple[str, int]:
    """``seats.stopped_by``, or Ctrl-C's where nothing loaded seats (a command that only reads
    a database: only Ctrl-C interrupts it)."""
    import sys

    seats = sys.modules.get("tournament.play.seats")
    return seats.stopped_by() if seats is not None else ("interrupted", 130)
