"""MkDocs hook: the command reference, rendered from the argument parsers (never written twice).

A page holding the marker below gets, in its place, ``tournament --help`` and every
command's help as ``tournament.cli.build_parser()`` prints it.
"""

from __future__ import annotations

import argparse
import os
from typing import Any

MARKER = "<!-- cli-reference -->"


def render() -> str:
    """The help of the tool and of each of its commands, as Markdown."""
    from tournament.cli import build_parser

    kept = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps to the terminal's width: make it fixed
    try:
        parser = build_parser()
        (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        parts = ["## tournament", "", "```text", parser.format_help().rstrip(), "```", ""]
        for name, command in sub.choices.items():
            parts += [f"## tournament {name}", "", "```text", command.format_help().rstrip(),
                      "```", ""]
    finally:
        if kept is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = kept
    return "\n".join(parts)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Put the rendered reference where a page holds the marker."""
    if MARKER in markdown:
        return markdown.replace(MARKER, render())
    return markdown
