"""Checking what a TOML file holds: one reader for every kind of file (arenas, tournaments), so
that the same fault is worded the same way in each; a fault names the file, the key and what
is wrong (``file: key: fault``)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any

from tournament.errors import SpecError
from tournament.text import did_you_mean


def spec_error(source: str, key: str | None, fault: str) -> SpecError:
    """The error of a fault in a file other than an arena file."""
    return SpecError(f"{source}: {key}: {fault}" if key else f"{source}: {fault}")


def kind_of(value: Any) -> str:
    """How a fault names a value that has the wrong type (``the string 'x'``, ``a list``)."""
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, int):
        return f"the integer {value}"
    if isinstance(value, float):
        return f"the number {value}"
    if isinstance(value, str):
        return f"the string {value!r}"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def is_int(value: Any) -> bool:
    """An integer that is not a boolean (TOML's booleans are Python ints)."""
    return isinstance(value, int) and not isinstance(value, bool)


class Checker:
    """Reads the values of one parsed file; each reader returns the value or raises the
    file's error (``error(source, key, fault)``: ``ArenaError`` for arena files, else a
    ``SpecError``)."""

    def __init__(self, source: str,
                 error: Callable[[str, str | None, str], Exception] = spec_error) -> None:
        self.source = source
        self.error = error

    def fail(self, key: str | None, fault: str) -> Exception:
        """The error for ``fault`` at ``key`` (None: the whole file)."""
        return self.error(self.source, key, fault)

    def check_keys(self, table: dict[str, Any], allowed: Iterable[str], prefix: str = "") -> None:
        """Refuse a key of ``table`` that is not ``allowed`` (``prefix``: the table's key)."""
        allowed = set(allowed)
        for key in table:
            if key not in allowed:
                where = f"{prefix}.{key}" if prefix else key
                raise self.fail(where, f"unknown key{did_you_mean(str(key), sorted(allowed))} "
                                       f"(expected one of: {', '.join(sorted(allowed))})")

    def require(self, table: dict[str, Any], keys: Iterable[str], prefix: str = "") -> None:
        """Refuse a table that lacks one of ``keys``."""
        for key in keys:
            if key not in table:
                raise self.fail(f"{prefix}.{key}" if prefix else key, "is missing")

    def table(self, value: Any, key: str) -> dict[str, Any]:
        """A table."""
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, not {kind_of(value)}")
        return value

    def integer(self, value: Any, key: str, *, minimum: int | None = None,
                maximum: int | None = None, unit: str = "") -> int:
        """An integer, at least ``minimum`` and at most ``maximum`` where given (``unit``
        named in the fault)."""
        if not is_int(value):
            raise self.fail(key, f"must be an integer, not {kind_of(value)}")
        unit = f" {unit}" if unit else ""
        if maximum is not None and minimum is not None and not minimum <= value <= maximum:
            raise self.fail(key, f"must be from {minimum} to {maximum}{unit}, not {value}")
        if minimum is not None and value < minimum:
            raise self.fail(key, f"must be at least {minimum}{unit}, not {value}")
        if maximum is not None and value > maximum:
            raise self.fail(key, f"must be at most {maximum}{unit}, not {value}")
        return value

    def number(self, value: Any, key: str, *, above: float | None = None,
               minimum: float | None = None, below: float | None = None,
               maximum: float | None = None, unit: str = "") -> float:
        """A finite number within the bounds given (``above``/``below`` exclusive,
        ``minimum``/``maximum`` inclusive; ``unit`` named in the fault)."""
        bounds = [f"{word} {bound:g}" for word, bound in (
            ("above", above), ("at least", minimum), ("below", below), ("at most", maximum))
            if bound is not None]
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or (above is not None and not value > above)
                or (minimum is not None and not value >= minimum)
                or (below is not None and not value < below)
                or (maximum is not None and not value <= maximum)):
            shown = kind_of(value) if isinstance(value, (bool, str, list, dict)) else value
            what = " ".join(["a number", *([f"of {unit}"] if unit else []),
                             " and ".join(bounds)]).strip()
            raise self.fail(key, f"must be {what}, not {shown}")
        return float(value)

    def seconds(self, value: Any, key: str, *, maximum: float) -> float:
        """A number of seconds above 0 and at most ``maximum``."""
        return self.number(value, key, above=0, maximum=maximum, unit="seconds")

    def string(self, value: Any, key: str, *, blank: bool = True) -> str:
        """A string (``blank`` off: with more than white space)."""
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, not {kind_of(value)}")
        if not blank and not value.strip():
            raise self.fail(key, "must not be empty")
        return value

    def boolean(self, value: Any, key: str) -> bool:
        """true or false."""
        if not isinstance(value, bool):
            raise self.fail(key, f"must be true or false, not {kind_of(value)}")
        return value

    def choice(self, value: Any, key: str, choices: Iterable[Any]) -> Any:
        """One of ``choices``."""
        choices = tuple(choices)
        if isinstance(value, bool) or value not in choices:
            raise self.fail(key, f"must be one of {', '.join(map(str, choices))}, not "
                                 f"{value!r}")
        return value

    def within(self, key: str, read: Callable[[], Any]) -> Any:
        """What ``read`` returns; a ``SpecError`` it raises becomes the file's fault at
        ``key`` (a spec checked where it is defined, such as an engine's)."""
        try:
            return read()
        except SpecError as exc:
            raise self.fail(key, str(exc)) from None
