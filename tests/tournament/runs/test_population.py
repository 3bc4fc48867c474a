"""League populations: grids of parameter values in a league file, and the built-ins'
variants."""

from __future__ import annotations

import pytest

from tournament.errors import SpecError
from tournament.runs.config import load_config
from tournament.runs.population import builtin_population, grid_labels, load_league

LEAGUE = """
name = "ladder"
arenas = ["small"]
seeds = 200000
defenders = ["greedy",
             {strategy = "assign", grid = {cover = [0, 1], target = ["intercept", "position"]}}]
attackers = [{strategy = "drone", grid = {speed = [0.5, 1.0]}}, "scripted"]

[league]
budget = 500
target = ["nash", "top"]
top = 3
confidence = 0.9
weight_tolerance = 0.05
"""


def test_a_league_file_expands_its_grids_and_may_be_larger_than_a_run(tmp_path):
    path = tmp_path / "ladder.toml"
    path.write_text(LEAGUE.replace("200000", "100000"))
    config, options = load_league(path)
    assert config.defenders == ("greedy", "assign:cover=0,target=intercept",
                                "assign:cover=0,target=position",
                                "assign:cover=1,target=intercept",
                                "assign:cover=1,target=position")
    assert config.attackers == ("drone:speed=0.5", "drone:speed=1.0", "scripted")
    assert config.seeds == 100000 and config.total > 1_000_000  # more than a run plays in full
    assert options == {"budget": 500, "targets": ("nash", "top"), "top": 3,
                       "confidence": 0.9, "weight_tolerance": 0.05}


@pytest.mark.parametrize("change, fault", [
    (("seeds = 200000", "seeds = 200000"), "seeds: must be from 1 to 100000, not 200000"),
    (("seeds = 200000", "seeds = \"many\""), "seeds: must be an integer, not the string 'many'"),
    (("budget = 500", "budget = 0"), "league.budget: must be at least 1, not 0"),
    (("budget = 500", "budget = true"), "league.budget: must be an integer, not the boolean true"),
    (("top = 3", "depth = 3"), "league.depth: unknown key (expected one of: batch, budget, "
                               "confidence, draws, resolution, target, top, weight_tolerance)"),
    (("target = [\"nash\", \"top\"]", "target = \"elo\""),
     "league.target: must be one of nash, top, order, alpharank, not 'elo'"),
    (("target = [\"nash\", \"top\"]", "target = [\"nash\", \"elo\"]"),
     "league.target[1]: must be one of nash, top, order, alpharank, not 'elo'"),
    (("target = [\"nash\", \"top\"]", "target = []"), "league.target: must not be empty"),
    (("confidence = 0.9", "confidence = 1.0"),
     "league.confidence: must be a number above 0.5 and below 1, not 1.0"),
    (("weight_tolerance = 0.05", "weight_tolerance = \"small\""),
     "league.weight_tolerance: must be a number at least 0 and below 1, not the string 'small'"),
    (("weight_tolerance = 0.05", "resolution = 1"),
     "league.resolution: must be a number at least 0 and below 1, not 1"),
    (("weight_tolerance = 0.05", "draws = 2"), "league: draws: must be at least 4, not 2"),
    (("[league]", "league = 3\n[other]"), "league: must be a table, not the integer 3"),
    (("grid = {speed = [0.5, 1.0]}", "grid = {speed = []}"),
     "attackers[0].grid.speed: must not be empty"),
    (("grid = {speed = [0.5, 1.0]}", "grid = {speed = 0.5}"),
     "attackers[0].grid.speed: must be a list of values, not the number 0.5"),
    (("grid = {speed = [0.5, 1.0]}", "grid = {}"), "attackers[0].grid: must not be empty"),
    (("grid = {speed = [0.5, 1.0]}", "grid = {speed = [1]}, params = 3"),
     "attackers[0].params: must be a table, not the integer 3"),
    (("{strategy = \"drone\", grid", "{grid"),
     "attackers[0].strategy: is missing (a strategy name)"),
    (("{strategy = \"drone\", grid", "{strategy = \"drone\", seed = 1, grid"),
     "attackers[0].seed: unknown key (expected one of: grid, params, strategy)"),
])
def test_a_bad_league_file_is_refused_by_key(tmp_path, change, fault):
    path = tmp_path / "bad.toml"
    text = LEAGUE if change[0].startswith("seeds") else LEAGUE.replace("200000", "100000")
    assert change[0] in text
    path.write_text(text.replace(*change))
    with pytest.raises(SpecError) as info:
        load_league(path)
    assert str(info.value) == f"{path}: {fault}"


@pytest.mark.parametrize(("league", "tournament", "fault"), [
    ("seeds = 0", "seeds = 0", "seeds: must be from 1 to 100000, not 0"),
    ("defenders = [{strategy = \"greedy\", grid = {x = [1]}, colour = 1}]",
     "defenders = [{strategy = \"greedy\", colour = 1}]", "defenders[0].colour: unknown key"),
    ("defenders = [{grid = {x = [1]}}]", "defenders = [{params = {}}]",
     "defenders[0].strategy: is missing (a strategy name)"),
    ("defenders = [{strategy = \"greedy\", grid = {x = [1]}, params = []}]",
     "defenders = [{strategy = \"greedy\", params = []}]",
     "defenders[0].params: must be a table, not a list"),
])
def test_a_league_file_and_a_tournament_file_word_one_fault_alike(tmp_path, league,
                                                                   tournament, fault):
    texts = {}
    for kind, line, read in (("league", league, load_league), ("tournament", tournament,
                                                                load_config)):
        path = tmp_path / "f.toml"
        path.write_text(f"arenas = [\"small\"]\n{line}\n")
        with pytest.raises(SpecError) as info:
            read(path)
        texts[kind] = str(info.value).split(" (expected")[0]
    assert texts["league"] == texts["tournament"] == f"{tmp_path / 'f.toml'}: {fault}"


def test_the_builtins_variants_mix_their_families():
    defenders, attackers = builtin_population(40, 40)
    assert len(set(defenders)) == len(set(attackers)) == 40
    assert {d.partition(":")[0] for d in defenders} == {"greedy", "assign", "pursuit", "stay"}
    assert {a.partition(":")[0] for a in attackers} == {"drone", "scripted", "random-walk",
                                                        "stay"}
    assert grid_labels("drone", {"speed": [1, 2]}) == ["drone:speed=1", "drone:speed=2"]
    with pytest.raises(SpecError, match="--generate"):
        builtin_population(1000, 1)


@pytest.mark.parametrize(("entry", "fault"), [
    ("defenders = [\"asign\"]", "defenders: unknown strategy 'asign' (did you mean assign?)"),
    ("defenders = [{strategy = \"assign\", grid = {cuver = [0, 1]}}]",
     "defenders: strategy 'assign' has no parameter 'cuver'"),
])
def test_a_league_files_unplayable_entry_names_the_file(tmp_path, capsys, entry, fault):
    from tournament.cli import main

    path = tmp_path / "lg.toml"
    path.write_text(f"arenas = [\"small\"]\nattackers = [\"drone\"]\n{entry}\n")
    db = tmp_path / "league.sqlite"
    assert main(["league", str(path), "--budget", "10", "--db", str(db)]) == 2
    assert capsys.readouterr().err.startswith(f"error: {path}: {fault}")
    assert not db.exists()
