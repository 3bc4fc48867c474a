"""The league: per-pairing statistics, what it schedules, where it stops, and that its
matches are ordinary stored matches."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tournament.cli import main
from tournament.errors import SpecError
from tournament.runs.config import TournamentConfig
from tournament.runs.league import Assessment, League, LeagueOptions, Stats, ranking, schedule
from tournament.runs.runner import run_tournament
from tournament.runs.store import Store

SMALL = TournamentConfig(defenders=("greedy", "stay", "assign"),
                         attackers=("drone", "scripted", "random-walk"), arenas=("small",),
                         seeds=4, name="small-league")


def test_a_pairing_played_on_every_sample_is_known_exactly_and_one_unplayed_is_predicted():
    stats = Stats(2, 2, 3, top_value=2)
    for s, value in enumerate((0, 1, 2)):
        stats.add(0, 0, s, value)
    stats.add(0, 0, 0, 5)  # measured twice: counted once
    stats.add(0, 1, 0, 1)
    stats.add(1, 0, 0, 2)
    mean, se = stats.estimate()
    assert mean[0, 0] == 1 and se[0, 0] == 0 and stats.used == 5
    assert se[0, 1] > 0 and se[1, 0] > 0
    assert np.isfinite(mean[1, 1]) and se[1, 1] > 0  # predicted from its row and column
    assert stats.next_samples(0, 1, 5) == [1, 2] and stats.next_samples(0, 0, 1) == []


def _assessment(open_d, open_a, weight_d, weight_a) -> Assessment:
    teams = {"defenders": {"open": np.array(open_d), "weight_mean": np.array(weight_d)},
             "attackers": {"open": np.array(open_a), "weight_mean": np.array(weight_a)}}
    return Assessment(point={}, teams=teams)


def test_the_schedule_goes_to_the_pairings_open_places_depend_on():
    stats = Stats(3, 3, 10, top_value=2)
    rng = np.random.default_rng(0)
    for d in range(3):
        for a in range(3):
            for s in range(2):
                stats.add(d, a, s, float(rng.integers(0, 3)))
    # Only defender 2's Nash membership is open; the equilibrium's attacker is 0.
    picks = schedule(stats, _assessment([0, 0, 1], [0, 0, 0], [1, 0, 0], [1, 0, 0]),
                     LeagueOptions(targets=("nash",)), 6)
    assert len(picks) == 6 and {(d, a) for d, a, _ in picks} == {(2, 0)}
    assert sorted(s for *_, s in picks) == [2, 3, 4, 5, 6, 7]  # its next samples, in order
    # With the top 5 open for attacker 1, every defender's pairing with it is measured.
    picks = schedule(stats, _assessment([0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 0, 0]),
                     LeagueOptions(targets=("top",)), 9)
    assert {a for _, a, _ in picks} == {1} and {d for d, _, _ in picks} == {0, 1, 2}


def test_the_answer_of_a_payoff_matrix():
    payoff = np.array([[0.0, 2.0], [2.0, 0.0], [2.0, 2.0]])  # matching pennies and a loser
    answer = ranking(payoff, 2, ("nash", "top"))
    assert list(answer["nash"]["defenders"] > 0) == [True, True, False]
    assert answer["top"]["defenders"] == [0, 1] and answer["top"]["attackers"] == [0, 1]


def test_a_league_plays_stored_matches_reuses_them_and_keeps_its_budget(tmp_path):
    with Store(tmp_path / "l.sqlite") as store:
        full = run_tournament(store, SMALL, executor="serial")
        league = League(store, SMALL.__class__(**{**SMALL.__dict__, "name": "league"}),
                        LeagueOptions(budget=15, batch=5), executor="serial")
        result = league.run()
        assert (result.stopped, result.stats.used, result.played, result.reused) == (
            "budget", 15, 0, 15)  # the round robin's matches, by identity
        rows = list(store.matches(result.run.id, records=True))
        assert len(rows) == 15 and all(m["record"] for m in rows)
        by_key = {(m["arena"], m["defender"], m["attacker"], m["seed_index"]): m
                  for m in store.matches(full.run.id)}
        for m in rows:
            source = by_key[(m["arena"], m["defender"], m["attacker"], m["seed_index"])]
            assert m["infiltrations"] == source["infiltrations"]
        assert store.match_record(rows[0]["id"])["defender"] == rows[0]["defender"]


def test_a_league_that_cannot_settle_plays_the_round_robin_and_knows_it_exactly(tmp_path):
    # The two defenders play alike: which is first is a coin toss until every match is in.
    config = TournamentConfig(defenders=("assign", "assign:memory=4"),
                              attackers=("drone", "scripted"), arenas=("small",), seeds=3,
                              name="whole")
    options = LeagueOptions(batch=4, top=1, targets=("top",), draws=16)
    with Store(tmp_path / "w.sqlite") as store:
        result = League(store, config, options, executor="serial").run()
        assert (result.stopped, result.stats.used, result.played) == ("complete", 12, 12)
        full = run_tournament(store, TournamentConfig(**{**config.__dict__, "name": "full"}),
                              executor="serial")
        assert (full.played, full.reused) == (0, 12)
        means = np.zeros((2, 2))
        for m in store.summary_rows(full.run.id):
            means[sorted(config.defenders).index(m["defender"]),
                  sorted(config.attackers).index(m["attacker"])] += m["infiltrations"] / 3
        assert np.allclose(result.stats.estimate()[0], means)
        again = League(store, config, options, executor="serial").run()
        assert again.played == 0 and again.stats.used == 12  # resumed from its run


def test_league_options_are_checked():
    for bad in ({"budget": 0}, {"targets": ("elo",)}, {"confidence": 1.0}, {"draws": 2}):
        with pytest.raises(SpecError):
            LeagueOptions(**bad).check()


def test_the_league_command(tmp_path, capsys):
    db = str(tmp_path / "c.sqlite")
    args = ["league", "--defenders", "greedy", "stay", "--attackers", "drone", "scripted",
            "--arenas", "small", "--seeds", "3", "--jobs", "1", "--batch", "4", "--top", "1",
            "--db", db]
    assert main([*args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["used"] == out["played"] <= out["full"] == 12
    assert out["stopped"] in ("settled", "complete", "budget")
    entry = out["defenders"][0]
    assert set(entry) >= {"strategy", "matches", "score", "rank", "rank_interval", "top",
                          "nash", "settled"}
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "League defenders" in text and "stopped:" in text
    assert main(["matches", out["run"]["name"], "--db", db, "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["matches"]) == out["used"]
    assert main([*args, "--generate", "2", "2"]) == 2
    assert main(["league", "--generate", "999", "2", "--db", db]) == 2


def test_the_whole_order_and_nash_weights_settle_once_the_pairings_are_known():
    from tournament.runs.league import assess

    options = LeagueOptions(targets=("order", "nash"), weight_tolerance=0.01, draws=16)
    stats = Stats(2, 3, 2, top_value=2)
    for (d, a), value in np.ndenumerate(np.array([[0.0, 2.0, 1.0], [2.0, 0.0, 2.0]])):
        for s in range(2):
            stats.add(d, a, s, value)
    known = assess(stats, options, np.random.default_rng(0))
    assert known.settled and known.joint == {"order": 1.0, "nash": 1.0}
    partial = Stats(2, 3, 4, top_value=2)
    for (d, a), value in np.ndenumerate(np.array([[0.0, 2.0, 1.0], [2.0, 0.0, 2.0]])):
        partial.add(d, a, 0, value)
    assert not assess(partial, options, np.random.default_rng(0)).settled
    with pytest.raises(SpecError, match="weight tolerance"):
        LeagueOptions(weight_tolerance=1.5).check()
