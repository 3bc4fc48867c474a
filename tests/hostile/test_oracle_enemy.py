"""The enemy whose script a strategy is granted cannot make that strategy's fault."""

from __future__ import annotations

import pytest

from tests.conftest import plugins_loaded
from tournament.game.team import Team
from tournament.play.simple import play_match
from tournament.plugins.manager import shared_arena_registry, shared_strategy_registry

GRANTED = "lp-defense:predictor=known-path,oracle=true"


@pytest.fixture
def slow(monkeypatch):
    yield from plugins_loaded(monkeypatch, "tests.hostile.slow_script_plugin")


def _play(attacker: str, **kw):
    strategies = shared_strategy_registry()
    return play_match(shared_arena_registry().resolve("small"),
                      strategies.recipe(GRANTED, Team.DEFENDER),
                      strategies.recipe(attacker, Team.ATTACKER), 3, isolation="auto", **kw)


def test_an_enemy_slow_to_tell_its_script_does_not_time_the_asker_out(slow):
    """The enemy answers each script request within its own time limit; the time it took is
    not the asker's planning time, and the asker is not timed out by it."""
    record = _play("test-slow-script:seconds=1.97", time_limit=2.0)
    assert record.at_fault != "defender", record.message


def test_an_enemy_over_its_budget_while_telling_its_script_is_at_fault(slow):
    """An enemy that uses up its match's thinking time serving the oracle is at fault, not
    the strategy that asked."""
    record = _play("test-slow-script:seconds=1.2", time_limit=2.0, match_budget=3.0)
    assert record.status != "normal"
    assert record.at_fault == "attacker", (record.at_fault, record.message)
