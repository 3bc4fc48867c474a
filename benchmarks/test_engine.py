"""Engine speed on thesis-300, 3 v 3 (targets: one step < 50 us, a 100-step match < 20 ms).

Run with ``pytest benchmarks``; not part of the default test run.
"""

from __future__ import annotations

import numpy as np
import pytest

from tournament.game.rules import GameState
from tournament.play.simple import play_match
from tournament.plugins.manager import arena_registry, strategy_registry


@pytest.fixture(scope="module")
def thesis():
    return arena_registry().get("thesis-300")


@pytest.fixture(scope="module")
def registry():
    return strategy_registry()


def test_engine_step(benchmark, thesis):
    """One engine step: validate both teams' orders, move, apply the rules, record events."""
    defenders = np.array(thesis.defenders.start)
    a0, a1 = np.array([0, 19, 299]), np.array([1, 18, 298])
    state = GameState(thesis, defenders, a0)
    flip = [a1, a0]

    def step():
        state.advance(defenders, flip[state.step % 2])

    benchmark(step)
    assert state.active.all()


def test_match_100_steps_engine_only(benchmark, thesis, registry):
    """A whole 100-step match where both strategies stay: the engine's own cost per match."""
    record = benchmark(lambda: play_match(thesis, registry.create("stay"),
                                          registry.create("stay"), 1, max_steps=100))
    assert record.steps == 100


@pytest.mark.parametrize(("defender", "attacker"),
                         [("greedy", "scripted"), ("assign", "random-walk"), ("assign", "drone")])
def test_baseline_match(benchmark, thesis, registry, defender, attacker):
    """A whole match between baselines (ends when every attacker is intercepted or in)."""
    seeds = iter(range(10**6))
    record = benchmark(lambda: play_match(thesis, registry.create(defender),
                                          registry.create(attacker), next(seeds),
                                          max_steps=100))
    assert record.status == "normal"
