"""Errors the tool reports to its user as one clear message, never as a traceback."""

from __future__ import annotations

from pathlib import Path


class TournamentError(Exception):
    """Base of every error caused by user input: a file, a key, an argument."""


class ArenaError(TournamentError):
    """An arena file (or arena definition) is invalid; the message names file, key and fault."""

    def __init__(self, source: str, key: str | None, fault: str) -> None:
        self.source = source
        self.key = key
        self.fault = fault
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {fault}")


class SpecError(TournamentError):
    """A strategy or arena specification on the command line or in a file is invalid."""


class RegistrationError(TournamentError):
    """A plugin registered something invalid, or a name twice."""


def read_text(path: Path, what: str) -> str:
    """A text file's contents, or a SpecError naming the file: missing, a folder, unreadable."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(f"{path}: no such {what} file") from None
    except IsADirectoryError:
        raise SpecError(f"{path}: is a directory, not a {what} file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"{path}: cannot be read: {exc}") from None
