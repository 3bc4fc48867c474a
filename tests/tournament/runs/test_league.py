"""The league: per-pairing statistics, what it schedules, where it stops, and that its
matches are ordinary stored matches."""

from __future__ import annotations

import json
from collections import Counter

import numpy as np
import pytest

import tournament.runs.league as league_module
from tournament.cli import main
from tournament.errors import SpecError, TournamentError
from tournament.runs.config import TournamentConfig
from tournament.runs.league import (
    GUARD_SAMPLES,
    Assessment,
    League,
    LeagueOptions,
    Stats,
    assess,
    find_twins,
    first_picks,
    ranking,
    report,
    schedule,
    twin_checks,
)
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


def _saddle_stats(measured: int) -> Stats:
    """Three defenders and attackers whose game has a strict saddle point at (0, 0), each
    pairing measured on its first ``measured`` of 10 samples."""
    payoff = np.array([[0.5, 0.2, 0.1], [1.5, 1.0, 1.0], [0.6, 1.0, 1.0]])
    stats = Stats(3, 3, 10, top_value=2)
    for (d, a), value in np.ndenumerate(payoff):
        for s in range(measured):
            stats.add(d, a, s, float(value))
    return stats


def _assessment(stats: Stats, targets: tuple[str, ...], open_places: dict[str, list[bool]],
                top: int = 1) -> Assessment:
    """The point estimate of ``stats`` with every place settled (and in or out in every
    draw) but the ``open_places`` of each team."""
    point = ranking(stats.estimate()[0], top, targets)
    teams: dict[str, dict] = {}
    for team in ("defenders", "attackers"):
        opened = np.array(open_places.get(team, [False] * 3))
        figures: dict = {"settled": {t: ~opened for t in targets}}
        if "nash" in targets:
            figures["p_support"] = point["nash"]["support"][team].astype(float)
        members = np.isin(np.arange(3), point["top"][team])
        figures["p_top_in"], figures["p_top_out"] = members * 1.0, ~members * 1.0
        teams[team] = figures
    return Assessment(point=point, teams=teams)


def test_the_schedule_goes_to_the_pairings_open_places_depend_on():
    stats = _saddle_stats(5)
    # Only defender 2's Nash place is open; the equilibrium is (0, 0) and measured in full
    # where it is the value: defender 2's gain rests on its pairing with attacker 0.
    for s in range(5, 10):
        stats.add(0, 0, s, 0.5)
    assessment = _assessment(stats, ("nash",), {"defenders": [False, False, True]})
    picks = schedule(stats, assessment, LeagueOptions(targets=("nash",)), 5)
    assert len(picks) == 5 and {(d, a) for d, a, _ in picks} == {(2, 0)}
    assert sorted(s for *_, s in picks) == [5, 6, 7, 8, 9]  # its next samples, in order
    # With attacker 1's top place open, the defenders' pairings with it are measured.
    assessment = _assessment(stats, ("top",), {"attackers": [False, True, False]})
    picks = schedule(stats, assessment, LeagueOptions(targets=("top",), top=1), 9)
    assert {a for _, a, _ in picks} == {1} and {d for d, _, _ in picks} == {0, 1, 2}


def test_heavy_pairings_are_measured_before_a_place_resting_on_them_settles():
    # The equilibrium's strategies weigh 1: every pairing with one of them is heavy, and
    # measured on GUARD_SAMPLES samples before any place resting on it is settled.
    stats = _saddle_stats(2)
    assessment = _assessment(stats, ("nash",), {})
    picks = schedule(stats, assessment, LeagueOptions(targets=("nash",)), 100)
    heavy = {(0, a) for a in range(3)} | {(d, 0) for d in range(3)}
    per_pairing = Counter((d, a) for d, a, _ in picks)
    assert all(per_pairing[cell] >= GUARD_SAMPLES - 2 for cell in heavy)
    rng = np.random.default_rng(0)
    judged = assess(stats, LeagueOptions(targets=("nash",), draws=16), rng)
    assert not judged.teams["defenders"]["settled"]["nash"].any()
    full = _saddle_stats(GUARD_SAMPLES)
    judged = assess(full, LeagueOptions(targets=("nash",), draws=16), rng)
    assert judged.teams["defenders"]["settled"]["nash"][1]  # far out, now shown


def test_the_prior_of_an_unmeasured_pairing_is_additive_on_the_logit_scale():
    # A strong defender holds both attackers near 0; against a weak one the better attacker
    # shows: its unmeasured pairing with the weak defender is predicted high, not average.
    stats = Stats(2, 2, 10, top_value=2)
    for s in range(10):
        stats.add(0, 0, s, 0.0)
        stats.add(0, 1, s, float(s % 5 == 0))
        stats.add(1, 0, s, 1.0)
    prior = stats._prior()
    assert prior[1, 1] > prior[1, 0] > prior[0, 1] > prior[0, 0]
    assert prior[1, 1] > 0.6


def test_the_answer_of_a_payoff_matrix():
    payoff = np.array([[0.0, 2.0], [2.0, 0.0], [2.0, 2.0]])  # matching pennies and a loser
    answer = ranking(payoff, 2, ("nash", "top"))
    assert list(answer["nash"]["defenders"] > 0) == [True, True, False]
    assert list(answer["nash"]["support"]["defenders"]) == [True, True, False]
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


def _league_cells(store: Store, name: str, options: LeagueOptions) -> list[tuple[str, int]]:
    """The (arena, seed index) of each match a fresh league called ``name`` stores."""
    config = SMALL.__class__(**{**SMALL.__dict__, "name": name, "seeds": 8})
    result = League(store, config, options, executor="serial").run()
    return sorted((m["arena"], m["seed_index"]) for m in store.matches(result.run.id))


def test_the_order_a_league_measures_samples_in_is_its_runs_secret(tmp_path):
    # A strategy that can tell its seed index (the tournament seed guessed) and plays well
    # only on the first ones must not know which ones the league measures first.
    with Store(tmp_path / "o.sqlite") as store:
        config = SMALL.__class__(**{**SMALL.__dict__, "name": "a"})
        first = League(store, config, LeagueOptions(budget=4, batch=4), executor="serial")
        first.run()
        secret = store.league_secret(first.run_row.id)
        assert store.league_secret(first.run_row.id) == secret  # kept, not drawn again
        again = League(store, config, LeagueOptions(budget=8, batch=4), executor="serial")
        result = again.run()  # resumed: the same order, its stored matches where they were
        assert (again.order == first.order).all()
        assert (result.stats.used, result.played + result.reused) == (8, 4)
        seen = {cell for name in "bcdefgh" for cell in _league_cells(
            store, name, LeagueOptions(budget=3, batch=3))}
        assert len({index for _, index in seen}) > 1, seen  # not seed index 0 each time
        fixed = [_league_cells(store, name, LeagueOptions(budget=6, batch=6, order_seed=3))
                 for name in ("i", "j")]
        assert fixed[0] == fixed[1]  # an order seed given: the same order


def test_a_league_is_not_deleted_without_force_between_its_batches(tmp_path):
    path = tmp_path / "l.sqlite"
    refusals = []

    def delete_meanwhile(league: League) -> None:
        with Store(path) as other, pytest.raises(TournamentError) as refused:
            other.delete_run(league.run_row.id)
        refusals.append(str(refused.value))

    with Store(path) as store:
        league = League(store, SMALL.__class__(**{**SMALL.__dict__, "name": "league"}),
                        LeagueOptions(budget=10, batch=5), executor="serial",
                        on_batch=delete_meanwhile)
        result = league.run()
        assert result.stats.used == 10 and result.batches > 1
        assert not list(store.db.execute("SELECT * FROM claims"))  # let go when done
    assert len(refusals) == result.batches and all("is being played" in r for r in refusals)


def test_strategies_that_play_alike_are_one_and_tie(tmp_path):
    # assign and assign:memory=4 play every match alike on small: the league finds it from
    # their fingerprints, pools their matches and reports them tied, not ranked.
    config = TournamentConfig(defenders=("assign", "assign:memory=4", "stay"),
                              attackers=("drone", "scripted"), arenas=("small",), seeds=3,
                              name="whole")
    options = LeagueOptions(batch=4, top=1, targets=("top",), draws=16)
    with Store(tmp_path / "w.sqlite") as store:
        league = League(store, config, options, executor="serial")
        result = league.run()
        assert result.stopped in ("settled", "complete")
        assert league.twins.defenders[0] == league.twins.defenders[1] != league.twins.defenders[2]
        data = report(league, result)
        by_name = {e["strategy"]: e for e in data["defenders"]}
        assert by_name["assign"]["rank"] == by_name["assign:memory=4"]["rank"]
        assert by_name["assign"]["plays_alike"] == ["assign:memory=4"]
        full = run_tournament(store, TournamentConfig(**{**config.__dict__, "name": "full"}),
                              executor="serial")
        assert full.reused == result.stats.used  # every league match an ordinary stored one
        again = League(store, config, options, executor="serial").run()
        assert again.played == 0  # resumed from its run


def test_twins_are_told_apart_by_one_differing_match():
    stats = Stats(3, 4, 4, top_value=2)
    for d in range(3):
        for a in range(4):
            for s in range(4):
                stats.add(d, a, s, 0.0, fingerprint=100 + a * 10 + s + (d == 2) * 1000)
    twins = find_twins(stats)
    assert list(twins.defenders) == [0, 0, 1] and twins.confirmed("defenders").all()
    pooled = stats.pooled(twins)
    assert pooled.n.shape == (2, 4) and (pooled.n == 4).all()
    split = Stats(2, 4, 4, top_value=2)
    for a in range(4):
        for s in range(4):
            split.add(0, a, s, 1.0, fingerprint=7 + a)
            split.add(1, a, s, 1.0, fingerprint=7 + a + (a == 3 and s == 3))
    assert list(find_twins(split).defenders) == [0, 1]


def _first_pass(values: np.ndarray, fingerprints: np.ndarray) -> Stats:
    """The league's first pass (every probe, twin confirmation and check, class pairing),
    replayed on stored arrays (defenders x attackers x samples)."""
    stats = Stats(*values.shape, top_value=2)
    probes = (np.arange(values.shape[0]), np.arange(values.shape[1]))
    while picks := first_picks(stats, find_twins(stats), probes, 1000):
        for d, a, s in picks:
            stats.add(d, a, s, float(values[d, a, s]), int(fingerprints[d, a, s]))
    return stats


def test_strategies_taken_as_one_are_checked_on_every_seed(monkeypatch):
    # attackers 0 and 1 play alike on samples 0 to 2 (the probes' and the twin
    # confirmation's) and differ on the others, against every defender: without the checks
    # spread over the samples they are pooled, and the pooled row is the first one's
    values = np.zeros((4, 3, 10))
    values[:, 1, 3:] = 1.0
    fingerprints = np.arange(1, 121).reshape(4, 3, 10)
    fingerprints[:, 1, :3] = fingerprints[:, 0, :3]
    fingerprints[:, 1, 3:] += 1000
    monkeypatch.setattr(league_module, "TWIN_CHECK", 0)
    assert list(find_twins(_first_pass(values, fingerprints)).attackers) == [0, 0, 1]
    monkeypatch.setattr(league_module, "TWIN_CHECK", 2)
    assert list(find_twins(_first_pass(values, fingerprints)).attackers) == [0, 1, 2]


def test_the_answer_s_classes_are_checked_before_the_stop_where_the_first_pass_was_not():
    # attackers 0 and 1 play alike on every match: the first pass checks them against every
    # defender class, and the heavy classes' check before the stop asks for nothing more
    # while the classes stand; a class formed since (a new first member) is checked anew
    values = np.zeros((4, 3, 10))
    fingerprints = np.arange(1, 121).reshape(4, 3, 10)
    fingerprints[:, 1] = fingerprints[:, 0]
    stats = _first_pass(values, fingerprints)
    twins = find_twins(stats)
    assert list(twins.attackers) == [0, 0, 1]
    every = {"defenders": np.ones(4, dtype=bool), "attackers": np.ones(2, dtype=bool)}
    assert twin_checks(stats, twins, league_module.TWIN_HEAVY, every) == []
    assert twin_checks(stats, twins, league_module.TWIN_HEAVY + 1, every)
    regrouped = find_twins(stats)
    regrouped.defenders = np.array([0, 1, 1, 2])
    checks = twin_checks(stats, regrouped, league_module.TWIN_HEAVY,
                         {"defenders": np.ones(3, dtype=bool), "attackers": every["attackers"]})
    assert {(1, 2, 1), (2, 2, 1)} <= set(checks)  # the new class against attacker 2
    assert not any(stats.played[c] for c in checks)


def test_the_draws_carry_the_error_the_model_has_shown_on_held_out_pairings(monkeypatch):
    # an interaction the logit-additive model cannot fit (attacker 0 beats the second half
    # of the defenders, which hold every other attacker): measured on all but its row
    # and column's crossing, the model's held-out error is large, and an unmeasured
    # pairing's drawn means spread wider than its beta-binomial draws alone
    rng = np.random.default_rng(0)
    chance = np.full((8, 8), 0.1)
    chance[4:, 0], chance[:4, 1:] = 0.9, 0.5
    additive = Stats(8, 8, 6, top_value=2)
    mixed = Stats(8, 8, 6, top_value=2)
    for (d, a), p in np.ndenumerate(chance):
        for s in range(3 if (d, a) != (7, 0) else 0):
            mixed.add(d, a, s, float(rng.binomial(2, p)))
            additive.add(d, a, s, float(rng.binomial(2, 0.3)))
    assert mixed.model_error() > 1.5 * additive.model_error()
    spreads = {}
    for share in (0.0, 1.0):
        monkeypatch.setattr(league_module, "MODEL_SHARE", share)
        spreads[share] = mixed.draw(np.random.default_rng(1), 400)[:, 7, 0].std()
    assert spreads[1.0] > 1.2 * spreads[0.0]
    for s in range(3, 6):  # a pairing measured on every sample is known exactly
        mixed.add(0, 1, s, 1.0)
    assert np.isclose(mixed.draw(rng, 4)[:, 0, 1], mixed.s1[0, 1] / 6).all()


def test_a_tie_within_the_resolution_settles_the_top():
    # defenders 1 and 2 differ by 1 infiltration in 8 matches, 3 of 4 samples measured:
    # which is second is open, but they are tied within a resolution of 0.9
    stats = Stats(3, 2, 4, top_value=2)
    rng = np.random.default_rng(0)
    for (d, a), mean in np.ndenumerate(np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 1.25]])):
        for s in range(3):
            stats.add(d, a, s, round(mean) if s else mean * 4 - 3 * round(mean),
                      fingerprint=int(rng.integers(1, 1 << 30)))
    exact = assess(stats, LeagueOptions(targets=("top",), top=2, draws=64),
                   np.random.default_rng(0))
    tied = assess(stats, LeagueOptions(targets=("top",), top=2, draws=64, resolution=0.9),
                  np.random.default_rng(0))
    assert exact.teams["defenders"]["settled"]["top"][0]
    assert not exact.teams["defenders"]["settled"]["top"][1:].all()
    assert tied.teams["defenders"]["settled"]["top"].all()


def test_league_options_are_checked():
    for bad in ({"budget": 0}, {"targets": ("elo",)}, {"confidence": 1.0}, {"draws": 2},
                {"resolution": -0.1}):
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
    assert out["run"]["league"]  # as `runs --json` reads the run once its answer is kept
    entry = out["defenders"][0]
    assert set(entry) >= {"strategy", "matches", "score", "rank", "rank_interval", "top",
                          "nash", "settled"}
    assert main(args) == 0
    captured = capsys.readouterr()
    text = captured.out
    assert "League defenders" in text and "stopped:" in text
    assert "(--top)" not in captured.err  # two of each team: a top 1 says something
    assert main([*args, "--top", "2"]) == 0
    assert ("note: the league has 2 defenders, so each of them is in the top 2 (--top)"
            in capsys.readouterr().err)
    assert main(["matches", out["run"]["name"], "--db", db, "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["matches"]) == out["used"]
    assert main([*args, "--generate", "2", "2"]) == 2
    assert main(["league", "--generate", "999", "2", "--db", db]) == 2


def test_a_league_run_again_after_an_edit_names_the_pairings_stored_from_other_code(
        tmp_path, capsys, monkeypatch):
    from tournament.runs import identity

    db = str(tmp_path / "e.sqlite")
    args = ["league", "--defenders", "greedy", "stay", "--attackers", "drone", "scripted",
            "--arenas", "small", "--seeds", "2", "--jobs", "1", "--db", db]
    assert main([*args, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["changed_pairings"] == []
    real = identity.code_version
    monkeypatch.setattr(identity, "code_version", lambda cls, plugin=None: (
        "edited" if cls.name == "greedy" else real(cls, plugin)))
    assert main([*args, "--json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["played"] == 0 and out["changed_pairings"] == [["greedy", "drone"],
                                                              ["greedy", "scripted"]]
    assert "2 pairing(s)" in captured.err and "greedy (defenders)" in captured.err
    assert "--name NEW" in captured.err


def test_the_whole_order_and_nash_weights_settle_once_the_pairings_are_known():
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


def test_the_same_stored_matches_give_the_same_report(tmp_path, capsys):
    db = str(tmp_path / "league.sqlite")
    args = ["league", "--generate", "4", "4", "--arenas", "small", "--seeds", "3",
            "--budget", "30", "--batch", "8", "--jobs", "1", "--db", db, "--json"]
    reports = []
    for _ in range(2):
        assert main(args) == 0
        reports.append(json.loads(capsys.readouterr().out))
    first, again = reports
    assert (first["played"], again["played"], again["reused"]) == (30, 0, 0)
    for key in ("defenders", "attackers", "value", "joint", "settled", "used"):
        assert first[key] == again[key]


def test_a_league_counts_strategies_faults_apart_from_the_tools_errors(tmp_path, capsys,
                                                                       test_plugins):
    db = str(tmp_path / "faulty.sqlite")
    args = ["league", "--defenders", "test-raiser", "greedy", "--attackers", "drone",
            "scripted", "--arenas", "small", "--seeds", "2", "--jobs", "1", "--db", db]
    assert main([*args, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["used"], out["faults"], out["errors"]) == (8, 4, 0)  # the raiser's 4 matches
    assert main(args) == 0  # stored already: nothing played, nothing counted
    assert "played 0, reused 0, faults 0, errors 0)" in capsys.readouterr().out


def test_a_league_keeps_no_time_limit_given_on_the_command_line(tmp_path, capsys):
    db = str(tmp_path / "nolimit.sqlite")
    assert main(["league", "--generate", "3", "3", "--arenas", "small", "--seeds", "1",
                 "--budget", "4", "--batch", "4", "--jobs", "1", "--time-limit", "none",
                 "--db", db, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["run"]["config"]["time_limit"] is None


def test_a_long_variant_name_wraps_between_its_parameters_in_the_table(tmp_path, capsys,
                                                                        monkeypatch):
    monkeypatch.setenv("COLUMNS", "120")
    long = "assign:cover=0,memory=1,model=adaptive,target=intercept"
    assert main(["league", "--defenders", long, "stay", "--attackers", "drone", "--arenas",
                 "small", "--seeds", "2", "--jobs", "1", "--db", str(tmp_path / "w.sqlite")]
                ) == 0
    text = capsys.readouterr().out
    assert "assign: cover=0," in text  # as the run's tables write a variant
    assert "memory=1," in text and "model=adaptive," in text  # broken between parameters,
    assert "target=intercept" in text  # never inside one


def test_show_and_report_of_a_league_give_its_answer_first(tmp_path, capsys):
    """The stored matches of a league are the sample it chose: ``show`` and ``report`` give
    the league's own answer first, and say that their tables are not its ranking."""
    db = str(tmp_path / "a.sqlite")
    assert main(["league", "--defenders", "greedy", "stay", "--attackers", "drone", "scripted",
                 "--arenas", "small", "--seeds", "3", "--jobs", "1", "--batch", "4", "--db",
                 db, "--json"]) == 0
    answer = json.loads(capsys.readouterr().out)
    name = answer["run"]["name"]
    assert main(["show", name, "--db", db, "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["league"]["defenders"] == answer["defenders"]
    assert shown["league"]["used"] == answer["used"]
    assert main(["show", name, "--db", db]) == 0
    text = capsys.readouterr().out
    assert text.index("League defenders") < text.index("not of a round robin")
    assert main(["report", name, "--db", db, "--out", str(tmp_path / "r")]) == 0
    capsys.readouterr()
    report = (tmp_path / "r" / "report.md").read_text()
    assert report.index("## League answer") < report.index("## Summary")
    best = answer["defenders"][0]["strategy"]
    assert f"| 1 | {best} |" in report
    with Store(db) as store:  # a plain run has no league answer; a deleted league leaves none
        run_id = store.run(name).id
        store.delete_run(run_id, force=True)
        assert store.league_answer(run_id) is None


def test_show_of_a_league_run_played_on_by_run_gives_no_stale_answer(tmp_path, capsys):
    """``tournament run --resume`` of a league's run plays its round robin in full: the
    league's answer, of the few matches it chose, is then not the run's, and its tables are a
    round robin's, not the league's sample."""
    db = str(tmp_path / "s.sqlite")
    assert main(["league", "--defenders", "greedy", "stay", "--attackers", "drone", "scripted",
                 "--arenas", "small", "--seeds", "3", "--jobs", "1", "--batch", "4",
                 "--budget", "4", "--db", db, "--json"]) == 0
    answer = json.loads(capsys.readouterr().out)
    name = answer["run"]["name"]
    assert answer["used"] < answer["full"]
    assert main(["run", "--resume", name, "--db", db, "--jobs", "1"]) == 0
    capsys.readouterr()
    assert main(["show", name, "--db", db, "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["run"]["stored"] == answer["full"]
    assert "league" not in shown
    assert main(["show", name, "--db", db]) == 0
    text = capsys.readouterr().out
    assert "not of a round robin" not in text and "League defenders" not in text
