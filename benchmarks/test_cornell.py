"""The Cornell-like engine (target: a 300-sector, 3 v 3 match with a baseline strategy
under 0.5 s)."""

from __future__ import annotations

import itertools

import pytest

from tournament.cornell import CornellOptions, play_cornell
from tournament.plugins import arena_registry, strategy_registry


@pytest.mark.parametrize(("defender", "attacker", "latency"), [
    ("greedy", "scripted", 0.0), ("assign", "drone", 0.0), ("greedy", "scripted", 1.0),
    ("assign", "random-walk", 1.0)])
def test_cornell_match(benchmark, defender, attacker, latency):
    arena = arena_registry().get("thesis-300")
    registry = strategy_registry()
    seeds = itertools.count()
    options = CornellOptions(latency=latency, drop=0.1 if latency else 0.0)
    record = benchmark(lambda: play_cornell(arena, registry.create(defender),
                                            registry.create(attacker), next(seeds), options))
    assert record.status == "normal"
    benchmark.extra_info["steps"] = record.steps
