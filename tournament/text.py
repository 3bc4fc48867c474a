"""Text that came from untrusted code (a strategy's messages, figures, names), made safe to
store in SQLite and to print on a terminal."""

from __future__ import annotations

import re

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any

MAX_TEXT = 4000
"""Characters kept of one text from a strategy (a message, a figure's value)."""

_UNSAFE = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f\ud800-\udfff\u200b-\u200f\u202a-\u202e"
                     r"\u2066-\u2069]")


def clean(text: object, limit: int = MAX_TEXT) -> str:
    """``text`` as a string without control characters (newlines and tabs kept), lone
    surrogates or bidirectional overrides, cut to ``limit`` characters."""
    value = text if isinstance(text, str) else str(text)
    value = _UNSAFE.sub("\N{REPLACEMENT CHARACTER}", value)
    return value if len(value) <= limit else value[: limit - 1] + "\N{HORIZONTAL ELLIPSIS}"


def clean_data(value: Any) -> Any:
    """``value`` (JSON-like data) with every string in it ``clean``, keys too."""
    if isinstance(value, str):
        return clean(value)
    if isinstance(value, dict):
        return {clean_data(k): clean_data(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [clean_data(v) for v in value]
    return value


def did_you_mean(name: str, names: list[str], n: int = 1) -> str:
    """`` (did you mean A, B?)`` with up to ``n`` of ``names`` close to ``name``, or ""."""
    import difflib  # here: only a name not found needs it

    close = difflib.get_close_matches(name, names, n=n)
    return f" (did you mean {', '.join(close)}?)" if close else ""
