"""The architecture's rules hold (docs/architecture.md): the import contracts in
pyproject.toml, checked by import-linter; the types, checked by mypy; a function-level import
of the project says why; only the allowed functions are longer than 60 lines."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(*command: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *command], cwd=ROOT, capture_output=True, text=True,
                          timeout=600)


def test_the_import_contracts_are_kept():
    result = run("-c", "from importlinter.cli import lint_imports_command as lint; lint()",
                 "--no-cache")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


def test_the_types_check(tmp_path):
    result = run("-m", "mypy", "--cache-dir", str(tmp_path / "cache"))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Success" in result.stdout


SOURCES = sorted([*(ROOT / "tournament").rglob("*.py"), *(ROOT / "strategies").rglob("*.py")])

PENDING_IMPORTS: set[str] = set()
"""Modules whose function-level imports do not say why yet (their owners' edits are in
flight); take a module off once it is clean."""

LONG_FUNCTIONS = {
    # a command module's parsers, one add_argument after another
    "tournament/cli/reports.py:register", "tournament/cli/runs.py:register",
    # numeric kernels, read against the thesis's equations
    "tournament/planning/lp_model.py:_type_block", "tournament/planning/lp_backends.py:solve_flow",
    "tournament/planning/lp_backends.py:solve_step",
    "tournament/planning/rounding.py:round_first_move",
    "tournament/planning/predictor.py:propagate",
}
"""The functions of more than 60 lines that may stay so (docs/architecture.md, rule 8)."""


def functions(tree: ast.AST) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


def own(node: ast.stmt) -> bool:
    """An import of the project's own modules."""
    if isinstance(node, ast.ImportFrom):
        return node.level > 0 or (node.module or "").split(".")[0] in ("tournament", "strategies")
    return isinstance(node, ast.Import) and any(a.name.split(".")[0] == "tournament"
                                                 for a in node.names)


def silent_imports(path: Path) -> list[str]:
    """The function-level imports of the project's modules in ``path`` whose block of imports
    carries no comment (above it, or on one of its lines)."""
    lines = path.read_text().splitlines()
    found = []
    for fn in functions(ast.parse("\n".join(lines))):
        for node in ast.walk(fn):
            for body in (getattr(node, f, None) for f in ("body", "orelse", "finalbody")):
                block: list[ast.stmt] = []
                for statement in [*body, None] if isinstance(body, list) else ():
                    if isinstance(statement, (ast.Import, ast.ImportFrom)):
                        block.append(statement)
                        continue
                    if any(own(n) for n in block):
                        first, last = block[0].lineno - 1, block[-1].end_lineno or 0
                        if not any("#" in line for line in lines[first - 1:last]):
                            found += [f"{path.name}:{n.lineno}: {ast.unparse(n)}" for n in block]
                    block = []
    return sorted(set(found))


def test_a_function_level_import_of_the_project_says_why():
    silent = {str(p.relative_to(ROOT)): silent_imports(p) for p in SOURCES}
    assert {p: s for p, s in silent.items() if s and p not in PENDING_IMPORTS} == {}


def test_only_the_allowed_functions_are_longer_than_60_lines():
    long = set()
    for path in SOURCES:
        for fn in functions(ast.parse(path.read_text())):
            if (fn.end_lineno or 0) - fn.lineno + 1 > 60:
                long.add(f"{path.relative_to(ROOT)}:{fn.name}")
    assert long - LONG_FUNCTIONS == set()
