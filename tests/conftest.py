"""Shared fixtures; entry-point plugins are switched off so only built-ins and test plugins load."""

from __future__ import annotations

import os

os.environ["TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD"] = "1"

import copy
from pathlib import Path
from typing import Any

import pytest

from tournament.game.arena import Arena
from tournament.game.arena_file import arena_from_dict
from tournament.plugins import manager as plugins_module
from tournament.plugins.manager import arena_registry, strategy_registry

ROOT = Path(__file__).resolve().parents[1]

BASE_ARENA: dict[str, Any] = {
    "name": "test",
    "width": 7,
    "height": 7,
    "max_steps": 20,
    "defense_zone": {"sectors": [[3, 3]]},
    "low_energy_zone": {"ring": 1},
    "defenders": {"count": 1, "start": [[2, 3]]},
    "attackers": {"count": 1, "start": [[0, 0]]},
}


def make_arena(**overrides: Any) -> Arena:
    """An arena from BASE_ARENA with top-level keys replaced."""
    data = copy.deepcopy(BASE_ARENA)
    data.update(copy.deepcopy(overrides))
    return arena_from_dict(data, source="test.toml", default_name="test")


@pytest.fixture(scope="session")
def strategies():
    """The strategy registry (built-ins only)."""
    return strategy_registry()


@pytest.fixture(scope="session")
def arenas():
    """The arena registry (built-ins only)."""
    return arena_registry()


@pytest.fixture(scope="session")
def thesis(arenas) -> Arena:
    """The thesis-300 arena."""
    return arenas.get("thesis-300")


def plugins_loaded(monkeypatch, modules: str, *, everywhere: bool = False):
    """For a fixture: the plugin modules ``modules`` (``TOURNAMENT_PLUGINS``) loaded afresh
    for one test, and forgotten after it; ``everywhere``: in worker processes too (the
    project on their path) and with no arena kept from before."""
    monkeypatch.setenv("TOURNAMENT_PLUGINS", modules)
    if everywhere:
        monkeypatch.setenv("PYTHONPATH", str(ROOT) + os.pathsep
                           + os.environ.get("PYTHONPATH", ""))
        monkeypatch.setattr(plugins_module, "_ARENAS", {})
    monkeypatch.setattr(plugins_module, "_pm", None)
    yield
    plugins_module._pm = None


@pytest.fixture
def test_plugins(monkeypatch):
    """The misbehaving and hostile strategies, registered here and in every worker process."""
    yield from plugins_loaded(monkeypatch, "tests.plugin_strategies", everywhere=True)


@pytest.fixture(scope="session")
def browser():
    """A headless Chromium for the tests that load pages in a real browser (skipped without
    one; CI installs Debian's chromium)."""
    from tests.browser import Browser, chromium

    executable = chromium()
    if executable is None:
        pytest.skip("chromium is not installed: the browser tests need headless Chromium")
    started = Browser(executable)
    yield started
    started.close()
