"""Strategy variants: ``NAME`` or ``NAME:key=value,...``, values parsed as TOML scalars."""

from __future__ import annotations

import inspect
import math
import tomllib
import types
import typing
from dataclasses import dataclass, field
from typing import Any

from tournament.errors import SpecError


@dataclass(frozen=True)
class Variant:
    """A strategy name and the parameter values that make one variant of it."""

    name: str
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """The variant as written on a command line."""
        return format_label(self.name, self.params)


def parse_variant(spec: str) -> Variant:
    """Parse ``NAME`` or ``NAME:key=value,...`` (values are TOML scalars, or bare strings)."""
    if not isinstance(spec, str) or not spec.strip():
        raise SpecError(f"strategy spec {spec!r}: empty")
    name, sep, rest = spec.strip().partition(":")
    name = name.strip()
    if not name:
        raise SpecError(f"strategy spec {spec!r}: the name before ':' is missing")
    params: dict[str, Any] = {}
    if sep and rest.strip():
        for item in _split_top_level(rest, spec):
            key, eq, text = item.partition("=")
            key = key.strip()
            if not eq or not key:
                raise SpecError(f"strategy spec {spec!r}: {item.strip()!r} is not key=value")
            if not key.replace("_", "a").isalnum():
                raise SpecError(f"strategy spec {spec!r}: {key!r} is not a parameter name")
            if key in params:
                raise SpecError(f"strategy spec {spec!r}: parameter {key!r} is given twice")
            params[key] = parse_value(text.strip(), spec)
    return Variant(name, params)


def parse_value(text: str, spec: str = "") -> Any:
    """A TOML scalar (``6``, ``0.95``, ``true``, ``"x"``); anything else is a bare string."""
    if not text:
        raise SpecError(f"strategy spec {spec!r}: a value is missing")
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        if text[0] in "\"'[{":
            raise SpecError(f"strategy spec {spec!r}: {text!r} is not a valid value") from None
        return text


def _split_top_level(text: str, spec: str) -> list[str]:
    """Split on commas that are not inside quotes or brackets (in a "..." string, as in
    TOML, a backslash escapes the next character: a nested spec's own quotes)."""
    items: list[str] = []
    current: list[str] = []
    depth, quote = 0, ""
    escaped = False
    for ch in text:
        if escaped:
            escaped = False
        elif quote == '"' and ch == "\\":
            escaped = True
        elif quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append("".join(current))
            current = []
            continue
        current.append(ch)
    if quote or depth:
        raise SpecError(f"strategy spec {spec!r}: unbalanced quotes or brackets")
    items.append("".join(current))
    return [i for i in items if i.strip()]


def format_value(value: Any) -> str:
    """A value as it would be written in a spec (TOML style)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        safe = value and all(c.isalnum() or c in "-_." for c in value)
        if safe and parse_value(value) == value:
            return value
        return _quoted(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return repr(value)


def format_label(name: str, params: dict[str, Any]) -> str:
    """``name`` or ``name:k=v,...`` with keys sorted."""
    if not params:
        return name
    return name + ":" + ",".join(f"{k}={format_value(params[k])}" for k in sorted(params))


def _written(value: Any) -> str:
    """A value as an error message shows it: as a spec writes it, a string always quoted."""
    return _quoted(value) if isinstance(value, str) else format_value(value)


def _quoted(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def coerce(value: Any, annotation: Any, where: str) -> Any:
    """Check ``value`` against a parameter annotation; ints are accepted for floats."""
    if annotation is Any or annotation is typing.Any or annotation is None:
        return value
    if annotation is inspect.Parameter.empty:
        raise SpecError(f"{where}: this parameter has no type annotation, so no value can be "
                        "checked; its author annotates it (as in k: int = 3)")
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        choices = typing.get_args(annotation)
        if value not in choices:
            raise SpecError(f"{where}: must be one of {', '.join(map(_written, choices))}, "
                            f"not {_written(value)}")
        return value
    if origin in (typing.Union, types.UnionType):
        errors = []
        for option in typing.get_args(annotation):
            if option is type(None):
                if value is None:
                    return None
                continue
            try:
                return coerce(value, option, where)
            except SpecError as exc:
                errors.append(str(exc))
        raise SpecError(errors[0] if errors else f"{where}: invalid value {_written(value)}")
    if annotation is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if not math.isfinite(value):
                raise SpecError(f"{where}: must be a finite number, not {_written(value)}")
            return float(value)
        raise SpecError(f"{where}: must be a number, not {_written(value)}")
    if annotation is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise SpecError(f"{where}: must be an integer, not {_written(value)}")
    if annotation is bool:
        if isinstance(value, bool):
            return value
        raise SpecError(f"{where}: must be true or false, not {_written(value)}")
    if annotation is str:
        if isinstance(value, str):
            return value
        raise SpecError(f"{where}: must be a string, not {_written(value)}")
    if isinstance(annotation, type) and not isinstance(value, annotation):
        raise SpecError(f"{where}: must be {annotation.__name__}, not {_written(value)}")
    return value
