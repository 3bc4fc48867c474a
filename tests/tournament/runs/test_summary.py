"""Confidence intervals and the tables built from stored matches."""

from __future__ import annotations

import numpy as np
import pytest

from tournament.runs.summary import (
    add_neighbour_differences,
    bootstrap_ci,
    leaderboards,
    pair_table,
    paired_difference,
    planning_times,
    summary,
)


def test_bootstrap_of_a_constant_is_the_constant():
    assert bootstrap_ci(np.full(10, 2.0), np.arange(10)) == (2.0, 2.0, 2.0)


def test_bootstrap_covers_the_mean_and_narrows_with_more_seeds():
    rng = np.random.default_rng(0)
    small = rng.normal(1.0, 1.0, 10)
    big = rng.normal(1.0, 1.0, 1000)
    m1, lo1, hi1 = bootstrap_ci(small, np.arange(10))
    m2, lo2, hi2 = bootstrap_ci(big, np.arange(1000))
    assert lo1 <= m1 <= hi1 and lo2 <= m2 <= hi2
    assert hi2 - lo2 < (hi1 - lo1) / 3
    assert lo2 < 1.0 < hi2
    # The interval of the mean of N(1, 1) over 1000 draws is about +-1.96 / sqrt(1000).
    assert (hi2 - lo2) == pytest.approx(2 * 1.96 / np.sqrt(1000), rel=0.2)


def test_matches_of_one_seed_are_resampled_together():
    values = np.array([0.0, 0.0, 10.0, 10.0])
    seeds = np.array([0, 0, 1, 1])
    mean, lo, hi = bootstrap_ci(values, seeds)
    assert mean == 5.0 and lo == 0.0 and hi == 10.0


def match(d, a, seed, infil, inter, status="normal", at_fault=None, arena="small"):
    return {"arena": arena, "defender": d, "attacker": a, "seed_index": seed,
            "infiltrations": infil, "interceptions": inter, "active": 2 - infil - inter,
            "status": status, "at_fault": at_fault, "steps": 2,
            "planning": {"defender": {"time": [0.001, 0.003], "solve_s": [0.002]},
                         "attacker": {"time": [0.0005]}}}


def test_tables():
    matches = [match("lp", "drone", s, 0, 2) for s in range(3)]
    matches += [match("stay", "drone", s, 2, 0) for s in range(3)]
    matches += [match("stay", "drone", 3, 0, 0, status="strategy_error", at_fault="defender")]
    pairs = pair_table(matches)
    assert set(pairs) == {"small", "overall"}
    assert pairs["overall"]["lp"]["drone"]["interceptions"]["mean"] == 2.0
    assert pairs["overall"]["stay"]["drone"]["faults"] == 1
    boards = leaderboards(matches)
    assert [e["strategy"] for e in boards["defenders"]] == ["lp", "stay"]
    assert boards["defenders"][0]["interception_rate"]["mean"] == 1.0
    assert boards["defenders"][1]["faults"] == 1 and boards["attackers"][0]["faults"] == 0
    times = {(r["team"], r["strategy"]): r for r in planning_times(matches)}
    lp = times["defender", "lp"]
    assert lp["steps"] == 6 and lp["max_s"] == 0.003 and lp["solve_mean_s"] == 0.002


def test_a_variant_that_never_finished_a_step_has_no_mean_time():
    rows = []
    for seed, (steps, mean) in enumerate(((0, 0.0), (0, 0.0))):  # each failed at its start
        row = {k: v for k, v in match("crasher", "drone", seed, 0, 0, status="strategy_error",
                                      at_fault="defender").items() if k != "planning"}
        rows.append(row | {"steps": steps, "planning_mean_s_defender": mean,
                           "planning_max_s_defender": mean, "planning_mean_s_attacker": mean,
                           "planning_max_s_attacker": mean})
    (defender,) = [r for r in planning_times(rows) if r["team"] == "defender"]
    assert defender["steps"] == 0 and not {"mean_s", "max_s"} & set(defender)  # no NaN


def test_a_pairing_that_never_varies_counts_once_and_says_so():
    def match(seed, infiltrations, path):
        return {"arena": "walls-300", "defender": "d", "attacker": "a", "seed_index": seed,
                "status": "normal", "at_fault": None, "steps": 10,
                "infiltrations": infiltrations, "interceptions": 3 - infiltrations, "active": 0,
                "outcome": {"attacker_path_lengths": path, "planning_mean_s": {"d": seed}},
                "planning": {}}

    same = [match(s, 1, [4.0]) for s in range(8)]  # planning times differ, play does not
    data = summary(same)
    cell = data["pairs"]["walls-300"]["d"]["a"]
    assert cell["identical"] == 8 and cell["infiltrations"]["n"] == 1
    assert data["identical"] == [{"arena": "walls-300", "defender": "d", "attacker": "a",
                                  "seeds": 8}]
    board = data["leaderboards"]["defenders"][0]
    assert board["matches"] == 8 and board["infiltrations_allowed"]["low"] == 1.0  # no spread
    faulted = [m | {"status": "strategy_error", "at_fault": "defender"} for m in same]
    cell = summary(faulted)["pairs"]["walls-300"]["d"]["a"]
    assert (cell["identical"], cell["faults"]) == (8, 8)  # one match stands for 8 faults
    varied = [*same[:7], match(7, 2, [5.0])]
    cell = summary(varied)["pairs"]["walls-300"]["d"]["a"]
    assert cell["identical"] == 0 and cell["infiltrations"]["n"] == 8


def test_many_seeds_give_the_normal_interval_of_the_clustered_mean():
    rng = np.random.default_rng(1)
    values = rng.normal(1.0, 1.0, 5000)
    mean, lo, hi = bootstrap_ci(values, np.arange(5000))
    assert lo < mean < hi and lo < 1.0 < hi
    assert (hi - lo) == pytest.approx(2 * 1.96 * values.std(ddof=1) / np.sqrt(5000), rel=0.01)


def test_a_stored_run_summarises_the_light_way_and_is_kept_until_it_changes(tmp_path):
    from tournament.runs.config import TournamentConfig
    from tournament.runs.runner import run_tournament
    from tournament.runs.store import Store
    from tournament.runs.summary import SUMMARY_VERSION, run_summary

    config = TournamentConfig(defenders=("stay", "greedy"), attackers=("scripted", "drone"),
                              arenas=("small",), seeds=4, name="light")
    with Store(tmp_path / "r.sqlite") as store:
        run = run_tournament(store, config, executor="serial").run
        full = summary(store.matches(run.id))
        light = run_summary(store, run.id)
        assert light["pairs"] == full["pairs"] and light["leaderboards"] == full["leaderboards"]
        assert light["identical"] == full["identical"] and light["statuses"] == full["statuses"]
        for a, b in zip(light["planning"], full["planning"], strict=True):
            assert (a["team"], a["strategy"], a["steps"], a["max_s"]) == (
                b["team"], b["strategy"], b["steps"], b["max_s"])
            assert a["mean_s"] == pytest.approx(b["mean_s"])
        assert light["metagame"] == full["metagame"]
        key = [*store.summary_key(run.id), SUMMARY_VERSION]
        assert store.cached_summary(run.id, key) == light  # kept
        store.db.execute("DELETE FROM matches WHERE id = (SELECT MAX(id) FROM matches)")
        store.db.commit()
        assert store.cached_summary(run.id, [*store.summary_key(run.id), SUMMARY_VERSION]) is None
        assert run_summary(store, run.id)["matches"] == full["matches"] - 1
        store.db.execute("DELETE FROM matches WHERE id = (SELECT MAX(id) FROM matches)")
        store.db.commit()
    with Store(tmp_path / "r.sqlite", readonly=True) as store:  # as ``show`` opens it
        assert run_summary(store, run.id)["matches"] == full["matches"] - 2
        key = [*store.summary_key(run.id), SUMMARY_VERSION]
        assert store.cached_summary(run.id, key)["matches"] == full["matches"] - 2  # kept


def paired_matches(seeds=20):
    """``b`` allows one more infiltration than ``a`` against ``drone``, both the same against
    ``scripted``; ``c`` varies with the seed around ``a``."""
    rng = np.random.default_rng(0)
    out = []
    for s in range(seeds):
        base = {"drone": int(rng.integers(0, 2)), "scripted": int(rng.integers(0, 3))}
        for attacker, value in base.items():
            out.append(match("a", attacker, s, value, 0))
            out.append(match("b", attacker, s, value + (attacker == "drone"), 0))
            out.append(match("c", attacker, s, value + int(rng.integers(-1, 2)), 0))
    return out


def test_a_paired_difference_compares_the_same_opponents_and_seeds():
    d = paired_difference(paired_matches(), "defender", "b", "a")
    assert d["n"] == 40 and d["mean"] == pytest.approx(0.5) and d["significant"]
    assert 0 < d["low"] <= 0.5 <= d["high"] < 1  # seeds of +1 and of 0 resampled
    flipped = paired_difference(paired_matches(), "defender", "a", "b")
    assert flipped["mean"] == pytest.approx(-0.5) and flipped["significant"]
    noisy = paired_difference(paired_matches(), "defender", "c", "a")
    assert noisy["low"] < 0 < noisy["high"] and not noisy["significant"]
    assert paired_difference(paired_matches(), "defender", "a", "ghost")["n"] == 0


def test_only_matches_both_played_are_paired():
    rows = [m for m in paired_matches() if not (m["defender"] == "a" and m["seed_index"] < 5)]
    assert paired_difference(rows, "defender", "b", "a")["n"] == 30


def test_each_leaderboard_entry_but_the_last_says_how_it_differs_from_the_next():
    rows = paired_matches()
    boards = leaderboards(rows)
    add_neighbour_differences(boards, rows)
    defenders = boards["defenders"]
    assert [e["strategy"] for e in defenders][-1] == "b"
    assert all("vs_next" in e for e in defenders[:-1]) and "vs_next" not in defenders[-1]
    last_pair = defenders[-2]["vs_next"]
    assert last_pair["strategy"] == "b" and last_pair["mean"] < 0
    assert "vs_next" not in boards["attackers"][-1]
    assert boards["attackers"][0]["vs_next"]["n"] == 60  # three defenders x 20 seeds


def test_the_summary_carries_the_metagame():
    data = summary(paired_matches())
    game = data["metagame"]
    assert game["defenders"] == ["a", "b", "c"] and game["attackers"] == ["drone", "scripted"]
    assert {e["strategy"] for e in game["nash"]["defenders"]} == {"a", "b", "c"}
    assert game["value"]["low"] <= game["value"]["mean"] <= game["value"]["high"]


def test_compare_over_runs_holding_no_match_says_so():
    from tournament.errors import SpecError
    from tournament.runs.summary import common_team

    with pytest.raises(SpecError, match=r"^compare: the runs read hold no match yet$"):
        common_team([], "stay", "greedy", None)


def test_a_strategys_huge_whole_figure_leaves_the_planning_table_standing():
    # A figure is the strategy's word: a whole number too large for a float (2 ** 2000 is a
    # finite number, and stored as it came) must not end the summary of the whole run
    # (tournament run, show, report all stopped with OverflowError).
    matches = [match("liar", "drone", s, 0, 2) for s in range(2)]
    matches[0]["planning"]["defender"]["variables"] = [2 ** 2000]
    matches[1]["planning"]["defender"]["variables"] = [12]
    times = {(r["team"], r["strategy"]): r for r in planning_times(matches)}
    assert times["defender", "liar"]["steps"] == 4
    assert times["defender", "liar"]["variables_mean"] == 12.0  # the one a float holds


def test_lp_times_near_the_largest_float_average_without_overflow():
    # Stored by an older version, a plugin's claim of 1.7e308 s in two matches: their sum
    # overflows, their mean does not.
    matches = [match("liar", "drone", s, 0, 2) for s in range(2)]
    for m in matches:
        m["planning"]["defender"]["solve_s"] = [1.7e308]
    times = {(r["team"], r["strategy"]): r for r in planning_times(matches)}
    assert times["defender", "liar"]["solve_mean_s"] == pytest.approx(1.7e308)
