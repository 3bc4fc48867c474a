"""Errors the tool reports to its user as one clear message, never as a traceback."""

from __future__ import annotations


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


class EntryError(SpecError):
    """One entry of a tournament's configuration (``key``: arenas, defenders, attackers)
    names something that cannot be played; the message is ``key: fault``."""

    def __init__(self, key: str, fault: str) -> None:
        self.key = key
        self.fault = fault
        super().__init__(f"{key}: {fault}")


class RegistrationError(TournamentError):
    """A plugin registered something invalid, or a name twice."""


class ToolError(Exception):
    """The tool's own failure (the machine, the sandbox): neither the user's input nor a
    strategy's fault, so a match it stops is nobody's loss."""
