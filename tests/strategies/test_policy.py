"""A policy over the environments' encoding plays as a strategy, in matches and tournaments."""

from __future__ import annotations

import numpy as np
import pytest

from tournament.errors import SpecError
from tournament.game.team import Team
from tournament.play.encoding import n_actions, observation_size
from tournament.play.simple import play_match
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import run_tournament
from tournament.runs.store import Store

POLICIES = "tests.strategies.sample_policy"


def test_a_policy_that_stays_plays_the_stay_match(strategies, arenas):
    arena = arenas.get("thesis-300")
    mine = play_match(arena, strategies.create(f"policy:policy={POLICIES}:stay"),
                      strategies.create("scripted"), 3)
    theirs = play_match(arena, strategies.create("stay"), strategies.create("scripted"), 3)
    assert mine.defender_positions == theirs.defender_positions
    assert mine.attacker_positions == theirs.attacker_positions


def test_a_saved_linear_policy_loads_and_moves_legally(strategies, arenas, tmp_path):
    arena = arenas.get("walls-300")
    w = np.random.default_rng(0).normal(size=(observation_size(arena, Team.ATTACKER),
                                              n_actions(arena)))
    np.savez(tmp_path / "w.npz", w=w)
    spec = f"policy:policy={POLICIES}:linear,params={tmp_path / 'w.npz'}"
    record = play_match(arena, strategies.create("assign"), strategies.create(spec), 1)
    assert record.status == "normal" and record.steps > 1
    assert record.attacker_positions[1] != record.attacker_positions[0]


def test_bad_policies_are_clear_errors(strategies, tmp_path):
    for spec, words in (("policy", "module:attribute"),
                        ("policy:policy=nomodule", "module:attribute"),
                        (f"policy:policy={POLICIES}:linear,params={tmp_path}/none.npz",
                         "not a file")):
        with pytest.raises((SpecError, ValueError), match=words):
            strategies.create(spec)


def test_a_policy_plays_isolated_and_under_the_time_limit(tmp_path):
    config = TournamentConfig(defenders=(f"policy:policy={POLICIES}:stay",
                                         f"policy:policy={POLICIES}:slow"),
                              attackers=("scripted",), arenas=("small",), seeds=1,
                              time_limit=0.5, name="policies")
    with Store(tmp_path / "p.sqlite") as store:
        run = run_tournament(store, config, jobs=1).run
        rows = {m["defender"]: m for m in store.matches(run.id)}
    assert rows[f"policy:policy={POLICIES}:stay"]["status"] == "normal"
    slow = rows[f"policy:policy={POLICIES}:slow"]
    assert slow["status"] == "timeout" and slow["at_fault"] == "defender"


def test_units_a_policy_sends_into_one_sector_do_not_end_the_match(strategies, arenas):
    """A policy that sends every unit the same way plays on: clashes stay, as in the envs."""
    arena = arenas.get("small")
    record = play_match(arena, strategies.create("stay"),
                        strategies.create(f"policy:policy={POLICIES}:east"), 0)
    assert record.status == "normal"
