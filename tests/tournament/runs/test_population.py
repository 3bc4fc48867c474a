"""League populations: grids of parameter values in a league file, and the built-ins'
variants."""

from __future__ import annotations

import pytest

from tournament.errors import SpecError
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
    (("seeds = 200000", "seeds = 200000"), "seeds: must be an integer from 1"),
    (("budget = 500", "budget = 0"), "league.budget: must be a positive integer"),
    (("top = 3", "depth = 3"), "league.depth: unknown key"),
    (("target = [\"nash\", \"top\"]", "target = \"elo\""), "league.target"),
    (("grid = {speed = [0.5, 1.0]}", "grid = {speed = []}"), "attackers[0].grid"),
])
def test_a_bad_league_file_is_refused_by_key(tmp_path, change, fault):
    path = tmp_path / "bad.toml"
    text = LEAGUE if change[0].startswith("seeds") else LEAGUE.replace("200000", "100000")
    path.write_text(text.replace(*change))
    with pytest.raises(SpecError, match=str(path)) as info:
        load_league(path)
    assert fault in str(info.value)


def test_the_builtins_variants_mix_their_families():
    defenders, attackers = builtin_population(40, 40)
    assert len(set(defenders)) == len(set(attackers)) == 40
    assert {d.partition(":")[0] for d in defenders} == {"greedy", "assign", "pursuit", "stay"}
    assert {a.partition(":")[0] for a in attackers} == {"drone", "scripted", "random-walk",
                                                        "stay"}
    assert grid_labels("drone", {"speed": [1, 2]}) == ["drone:speed=1", "drone:speed=2"]
    with pytest.raises(SpecError, match="--generate"):
        builtin_population(1000, 1)
