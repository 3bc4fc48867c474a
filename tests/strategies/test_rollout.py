"""Playing a match forward against the known LP attacks: the forecast is the match played."""

from __future__ import annotations

import numpy as np
import pytest

from tournament import Observation
from tournament.play.simple import play_match
from tournament.strategies import baseline
from tournament.strategies.attacker_models import AttackerModels
from tournament.strategies.baseline import Assignment
from tournament.strategies.rollout import play_forward


class Recording(Assignment):
    """The assignment defense, keeping its first forecast."""

    def _look_ahead(self, obs, followed):
        super()._look_ahead(obs, followed)
        if self.forecast is not None and not hasattr(self, "first"):
            self.first = (obs.step, self.forecast)


def test_the_forecast_is_the_match_then_played(thesis, strategies):
    defender = Recording(model="adaptive", known="lp", lookahead=60)
    record = play_match(thesis, defender, strategies.create("lp-attack"), 2)
    step, forecast = defender.first
    assert step == 3  # the model has foretold its first three moves
    assert forecast.ends and not forecast.infiltrated
    assert forecast.interceptions == 3
    played = slice(step + 1, record.steps + 1)
    assert [p.tolist() for p in forecast.defenders] == record.defender_positions[played]
    assert [p.tolist() for p in forecast.attackers] == record.attacker_positions[played]


def test_a_forecast_infiltration_is_stopped_by_posting_defenders(arenas, strategies):
    walls = arenas.get("walls-300")
    outcomes = []
    for lookahead in (0, 40):
        defender = Recording(model="adaptive", known="lp", cover=2, lookahead=lookahead)
        record = play_match(walls, defender, strategies.create("lp-attack"), 0)
        outcomes.append(sum(e.kind == "infiltration" for e in record.events))
    assert outcomes == [1, 0]
    assert defender.posts  # defenders were posted to stop it
    assert {p.attacker for p in defender.posts} <= {0, 1, 2}


def test_a_search_out_of_time_posts_no_one(arenas, strategies, monkeypatch):
    monkeypatch.setattr(baseline, "SEARCH_SECONDS", 0.0)
    defender = Recording(model="adaptive", known="lp", cover=2, lookahead=40)
    record = play_match(arenas.get("walls-300"), defender, strategies.create("lp-attack"), 0)
    assert not defender.posts
    assert sum(e.kind == "infiltration" for e in record.events) == 1


def test_nothing_is_forecast_against_attackers_no_model_foretells(thesis, strategies):
    defender = Recording(known="lp", lookahead=40)
    record = play_match(thesis, defender, strategies.create("drone"), 1)
    assert record.steps > 3 and not hasattr(defender, "first") and not defender.posts


@pytest.mark.parametrize(("params", "message"), [
    ({"lookahead": -1}, "at least 0 steps"),
    ({"lookahead": 10}, "needs known=lp"),
])
def test_lookahead_parameters_are_checked(params, message):
    with pytest.raises(ValueError, match=message):
        Assignment(**params)


def test_a_forecast_moves_on_a_step_when_the_match_follows_it(thesis, strategies):
    defender = Recording(model="adaptive", known="lp", lookahead=60)
    play_match(thesis, defender, strategies.create("lp-attack"), 5)
    step, forecast = defender.first
    later = forecast.advanced()
    assert len(later.defenders) == len(forecast.defenders) - 1
    assert np.array_equal(later.attackers[0], forecast.attackers[1])
    assert len(later.foretold) == len(forecast.foretold) - 1
    seen = Observation(step + 1, forecast.defenders[0], np.ones(3, bool),
                       forecast.attackers[0], forecast.active[0], forecast.attackers[0],
                       forecast.defenders[0])
    assert forecast.follows(seen)
    moved = seen.enemy.copy()
    moved[0] += 1
    assert not forecast.follows(Observation(step + 1, seen.own, seen.own_active, moved,
                                            seen.enemy_active, moved, seen.own))


def test_the_known_planners_run_once_a_step_with_the_look_ahead(thesis, strategies,
                                                                 monkeypatch):
    runs = []
    foretell = AttackerModels._foretell

    def counted(self, k, obs):
        out = foretell(self, k, obs)
        runs[-1] += out is not None
        return out

    monkeypatch.setattr(AttackerModels, "_foretell", counted)
    for lookahead in (0, 60):
        runs.append(0)
        defender = Assignment(model="adaptive", known="lp", lookahead=lookahead)
        play_match(thesis, defender, strategies.create("lp-attack"), 2)
    assert runs[0] > 40
    assert runs[1] == runs[0]  # the forecast's planner runs stand in for the match's


class Extending(Assignment):
    """The assignment defense, playing its first forecast forward in two goes and in one."""

    def _look_ahead(self, obs, followed):
        exact = all(self.models.foretold(int(a)) is not None
                    for a in np.flatnonzero(obs.enemy_active))
        if exact and not hasattr(self, "pair"):
            def decide(view, models):
                return self._decide(view, models, [])

            short = play_forward(self.arena, obs, self.models.fork(), decide, 5, 60)
            whole = play_forward(self.arena, obs, self.models.fork(), decide, 15, 60)
            self.pair = (short, short.extend(10), whole)
        super()._look_ahead(obs, followed)


def test_a_forecast_played_on_is_the_forecast_played_in_one_go(thesis, strategies):
    defender = Extending(model="adaptive", known="lp", lookahead=20)
    play_match(thesis, defender, strategies.create("lp-attack"), 3)
    short, extended, whole = defender.pair
    assert extended and len(short.defenders) == len(whole.defenders) == 15
    assert all(np.array_equal(a, b) for a, b in zip(short.defenders, whole.defenders,
                                                    strict=True))
    assert all(np.array_equal(a, b) for a, b in zip(short.attackers, whole.attackers,
                                                    strict=True))
    assert len(short.foretold) == len(whole.foretold) == 14
    assert (short.infiltrated, short.interceptions) == (whole.infiltrated, whole.interceptions)
