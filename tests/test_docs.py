"""The documentation site builds with ``mkdocs build --strict`` (no broken link, no missing
reference), and its command reference is rendered from the parsers."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def load_hook():
    spec = importlib.util.spec_from_file_location("cli_reference",
                                                  ROOT / "docs" / "hooks" / "cli_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_command_reference_holds_every_command():
    from tournament.cli import build_parser

    rendered = load_hook().render()
    (sub,) = [a for a in build_parser()._actions if hasattr(a, "choices") and a.choices]
    for name, parser in sub.choices.items():
        assert f"## tournament {name}\n" in rendered
        assert parser.format_usage().split()[2] == name  # "usage: tournament NAME ..."
    assert "tournament check" in rendered and "--isolation" in rendered


def test_the_site_builds_strictly(tmp_path):
    if importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec(
            "mkdocstrings_handlers") is None:
        pytest.skip("mkdocs and mkdocstrings are not installed (pip install -e '.[docs]')")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file",
         str(ROOT / "mkdocs.yml"), "--site-dir", str(tmp_path / "site")],
        capture_output=True, text=True, env=env, check=False, timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-4000:]
    cli = (tmp_path / "site" / "cli" / "index.html").read_text()
    assert "usage: tournament check" in cli
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert "check_strategy" in api and "resolve_clashes" in api


def test_rendering_leaves_the_terminal_width_alone(monkeypatch):
    monkeypatch.delenv("COLUMNS", raising=False)
    load_hook().render()
    assert "COLUMNS" not in os.environ
