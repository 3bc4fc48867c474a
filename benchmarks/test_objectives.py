"""Measurement, not a check: how often do the inner-product (4.16) and l1 (3.47) objectives
choose different first moves? Section 3.4.7 claims they have the same optimum; with a
fractional prediction (g-alt) they need not. The rate lands in the benchmark's extra_info."""

from __future__ import annotations

import numpy as np

from tournament import Team
from tournament.plugins.manager import arena_registry, strategy_registry

from .test_planners import observations


def test_inner_vs_l1_first_moves(benchmark):
    arena = arena_registry().get("thesis-300")
    registry = strategy_registry()
    states = observations(arena, registry, Team.DEFENDER, "lp-defense", "scripted", range(8))
    inner = registry.create("lp-defense")
    l1 = registry.create("lp-defense:objective=l1")
    for p in (inner, l1):
        p.start(arena, Team.DEFENDER, np.random.default_rng(0))
    differ = []

    def measure():
        differ.clear()
        for obs in states:
            a = np.asarray(inner.step(obs).destinations)
            b = np.asarray(l1.step(obs).destinations)
            differ.append(bool((a != b).any()))

    benchmark.pedantic(measure, rounds=1, iterations=1)
    rate = float(np.mean(differ))
    benchmark.extra_info["states"] = len(states)
    benchmark.extra_info["first_moves_differ"] = rate
    print(f"\ninner vs l1: first moves differ in {sum(differ)} of {len(states)} states "
          f"({100 * rate:.1f} %)")
    assert len(differ) == len(states) > 0
