"""The architecture's rules hold (docs/architecture.md): the import contracts in
pyproject.toml, checked by import-linter, and the types, checked by mypy."""

from __future__ import annotations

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
