"""The README, the docs and examples/ import only from the public face (``tournament``,
``tournament.testing``, ``tournament.rl``), so internal modules are free to move."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PUBLIC = {"tournament", "tournament.testing", "tournament.rl"}


def python_sources() -> list[tuple[str, str]]:
    """(where, code) of every Python code block of the README and docs/, and every example."""
    out = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        blocks = re.findall(r"^```python[^\n]*\n(.*?)^```", page.read_text(), re.S | re.M)
        out += [(f"{page.relative_to(ROOT)} block {i + 1}", code) for i, code in
                enumerate(blocks)]
    out += [(str(path.relative_to(ROOT)), path.read_text())
            for path in sorted((ROOT / "examples").rglob("*.py")) if "build" not in path.parts]
    return out


def tournament_imports(code: str) -> list[str]:
    """The modules of the ``tournament`` package that ``code`` imports."""
    names = []
    for node in ast.walk(ast.parse(code)):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
    return [n for n in names if n == "tournament" or n.startswith("tournament.")]


def test_there_is_code_to_check():
    wheres = [where for where, _ in python_sources()]
    assert any(w.startswith("docs/") for w in wheres)
    assert any(w.startswith("examples/strategy-plugin") for w in wheres)


@pytest.mark.parametrize(("where", "code"),
                         [pytest.param(w, c, id=w) for w, c in python_sources()])
def test_only_the_public_face_is_imported(where, code):
    private = sorted(set(tournament_imports(code)) - PUBLIC)
    assert not private, f"{where} imports {private}: import from {sorted(PUBLIC)}"
