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


@pytest.fixture
def askers(monkeypatch):
    yield from plugins_loaded(monkeypatch, "tests.hostile.oracle_review_plugin")


def test_an_asker_cannot_make_the_enemy_forfeit_by_asking_its_script_over_and_over(askers):
    """The enemy's time telling its script is no longer the asker's: a strategy granted the
    oracle that asks it again and again, at little cost of its own, must not use up the
    enemy's thinking time for the match and win by the enemy's fault."""
    strategies = shared_strategy_registry()
    record = play_match(shared_arena_registry().resolve("small"),
                        strategies.recipe("test-oracle-drain:oracle=true", Team.DEFENDER),
                        strategies.recipe("drone", Team.ATTACKER), 3, isolation="auto",
                        time_limit=10.0, match_budget=1.0)
    assert record.at_fault != "attacker", record.message


@pytest.mark.parametrize("isolation", ["none", "process"])
def test_calls_that_nest_in_one_child_are_served(askers, isolation):
    """Both teams granted the oracle: the defender asks the attacker's script, whose script
    asks the defender's, a call of the defender's inside its own step. In a process of its
    own as in the engine's, it is served, and nobody is at fault."""
    strategies = shared_strategy_registry()
    record = play_match(shared_arena_registry().resolve("small"),
                        strategies.recipe("test-oracle-nested:oracle=true", Team.DEFENDER),
                        strategies.recipe("test-oracle-nested:script_asks=true,oracle=true",
                                          Team.ATTACKER), 3, isolation=isolation,
                        time_limit=5.0, max_steps=5)
    assert record.status == "normal", record.message


@pytest.mark.parametrize("isolation", ["none", "process"])
def test_a_fault_of_a_script_asked_inside_its_own_step_is_its_own(askers, isolation):
    """The defender's script, asked inside its own step (both granted), raises: the defender
    is at fault for it, even where its step swallows what its oracle call raised."""
    strategies = shared_strategy_registry()
    record = play_match(shared_arena_registry().resolve("small"), strategies.recipe(
        "test-oracle-nested:script_raises=true,oracle=true", Team.DEFENDER),
        strategies.recipe("test-oracle-nested:script_asks=true,oracle=true", Team.ATTACKER), 3,
        isolation=isolation, time_limit=5.0, max_steps=5)
    assert record.at_fault == "defender" and record.status == "strategy_error", record.message
    assert "no script" in record.message


@pytest.mark.parametrize("isolation", ["none", "process"])
def test_a_nested_script_fault_in_the_last_step_still_counts(askers, isolation):
    """The attacker's script, asked inside its own step by the defender's script (both
    granted), raises in the match's only step: the match ends at the attacker's fault, not
    as a normal match with the fault lost."""
    strategies = shared_strategy_registry()
    record = play_match(shared_arena_registry().resolve("small"), strategies.recipe(
        "test-oracle-nested:script_asks=true,step_asks=false,oracle=true", Team.DEFENDER),
        strategies.recipe("test-oracle-nested:script_raises=true,oracle=true", Team.ATTACKER),
        3, isolation=isolation, time_limit=5.0, max_steps=1)
    assert record.at_fault == "attacker" and record.status == "strategy_error", record.message
    assert "no script" in record.message
