"""The example tournament files load, and name variants that exist."""

from __future__ import annotations

from pathlib import Path

import pytest

from tournament.plugins.manager import arena_registry, strategy_registry
from tournament.runs.config import load_config

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("path", sorted((ROOT / "examples").glob("*.toml")), ids=lambda p: p.name)
def test_example_tournament_loads_with_known_arenas_and_strategies(path):
    config = load_config(path)
    known = set(arena_registry().names())
    assert set(config.arenas) <= known
    registry = strategy_registry()
    for spec in (*config.defenders, *config.attackers):
        registry.create(spec)  # raises on an unknown strategy or parameter
