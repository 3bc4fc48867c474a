"""Tournament files: variants, arenas, seeds, overrides; faults name file, key and fault."""

from __future__ import annotations

import pytest

from tournament.errors import SpecError
from tournament.runs.config import TournamentConfig, config_from_dict, load_config


def test_a_full_file(tmp_path):
    path = tmp_path / "cup.toml"
    path.write_text('''
name = "cup"
seed = 7
seeds = 4
arenas = ["thesis-300", "mine.toml"]
time_limit = 2.5
max_steps = 40
defenders = ["greedy", { strategy = "lp-defense", params = { horizon = 4, w_lz = 0.05 } }]
attackers = ["drone:speed=0.5"]
[rules]
swap_intercepts = false
''')
    config = load_config(path)
    assert config.name == "cup" and config.seed == 7 and config.seeds == 4
    assert config.defenders == ("greedy", "lp-defense:horizon=4,w_lz=0.05")
    assert config.attackers == ("drone:speed=0.5",)
    assert config.arenas == ("thesis-300", str(tmp_path / "mine.toml"))
    assert config.rules == {"swap_intercepts": False} and config.time_limit == 2.5
    assert config.total == 2 * 1 * 2 * 4


def test_defaults_and_names():
    default = TournamentConfig()
    assert default.run_name == "default" and default.total > 0
    other = TournamentConfig(seeds=2)
    assert other.run_name.startswith("run-") and other.run_name != default.run_name
    assert TournamentConfig.from_dict(other.to_dict()) == other


@pytest.mark.parametrize(("data", "message"), [
    ({"colour": 1}, "t.toml: colour: unknown key"),
    ({"seeds": 0}, "t.toml: seeds: must be from 1 to 100000, not 0"),
    ({"seeds": "3"}, "t.toml: seeds: must be an integer"),
    ({"time_limit": -1},
     "t.toml: time_limit: must be a number of seconds above 0 and at most 3600"),
    ({"time_limit": float("nan")}, "t.toml: time_limit: must be a number of seconds"),
    ({"time_limit": float("inf")}, "t.toml: time_limit: must be a number of seconds"),
    ({"seeds": 100_000_000}, "t.toml: seeds: must be from 1 to 100000"),
    ({"seeds": 100_000, "defenders": ["stay", "greedy"], "attackers": ["drone", "scripted"],
      "arenas": ["small", "thesis-300", "walls-300"]},
     "t.toml: 1200000 matches (3 arenas x 2 defenders x 2 attackers x 100000 seeds)"),
    ({"seed": -1}, "t.toml: seed: must be from 0 to"),
    ({"max_steps": 10**9}, "t.toml: max_steps: must be from 1 to 100000"),
    ({"isolation": "docker"}, "t.toml: isolation: must be one of auto, none, process"),
    ({"memory_limit": 1}, "t.toml: memory_limit: must be from 64 to 1048576 MiB, not 1"),
    ({"memory_limit": "64"}, "t.toml: memory_limit: must be an integer, not the string '64'"),
    ({"pairing": "random"}, "t.toml: pairing: must be one of seed, match, not 'random'"),
    ({"rules": []}, "t.toml: rules: must be a table, not a list"),
    ({"engine": "warp"}, "t.toml: engine: unknown engine 'warp' (engines: simple, cornell)"),
    ({"defenders": [{"strategy": "stay", "oracle": "yes"}]},
     "t.toml: defenders[0].oracle: must be true or false"),
    ({"defenders": [{"strategy": "stay", "params": {"oracle": True}}]},
     "t.toml: defenders[0].params.oracle: the oracle is granted beside params"),
    ({"arenas": []}, "t.toml: arenas: must be a non-empty list"),
    ({"defenders": "greedy"}, "t.toml: defenders: must be a non-empty list"),
    ({"defenders": [":x=1"]}, "t.toml: defenders[0]: strategy spec"),
    ({"defenders": [{"params": {}}]}, "t.toml: defenders[0].strategy: is missing"),
    ({"defenders": [{"strategy": "x", "parms": {}}]}, "t.toml: defenders[0].parms: unknown"),
    ({"defenders": ["greedy", "greedy"]}, "t.toml: defenders: variant 'greedy' is listed twice"),
    ({"rules": {"swap": True}}, "t.toml: rules.swap: unknown key (expected one of: capture, "
                                "swap_intercepts)"),
    ({"rules": {"swap_intercepts": 1}}, "t.toml: rules.swap_intercepts: must be true or false"),
    ({"rules": {"capture": "near"}}, "t.toml: rules.capture: must be one of sector, adjacent"),
    ({"name": ""}, "t.toml: name: must not be empty"),
    ({"name": 3}, "t.toml: name: must be a string, not the integer 3"),
    ({"name": "../elsewhere"}, "t.toml: name: must not be a path"),
    ({"name": "two\nlines"}, "t.toml: name: must not hold control characters"),
    ({"name": "x" * 101}, "t.toml: name: has 101 characters, more than 100"),
    ({"name": "-x"}, "t.toml: name: must not start with -"),
])
def test_faults(data, message):
    with pytest.raises(SpecError) as info:
        config_from_dict(data, source="t.toml", default_name="t")
    assert message in str(info.value)


def test_file_faults(tmp_path):
    with pytest.raises(SpecError, match="no such tournament file"):
        load_config(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("seeds = [")
    with pytest.raises(SpecError, match=r"bad\.toml: is not valid TOML"):
        load_config(bad)


def test_a_file_whose_name_cannot_name_a_run_asks_for_a_name(tmp_path):
    path = tmp_path / "-cup.toml"
    path.write_text('arenas = ["small"]\n')
    with pytest.raises(SpecError, match=r"name: the file's name '-cup' cannot name a run"):
        load_config(path)
    path.write_text('name = "cup"\narenas = ["small"]\n')
    assert load_config(path).run_name == "cup"


def test_a_league_file_given_to_run_is_pointed_to_the_league_command(tmp_path):
    path = tmp_path / "ladder.toml"
    path.write_text('defenders = ["greedy"]\n[league]\nbudget = 10\n')
    with pytest.raises(SpecError, match=r"ladder.toml: league: is a league's table: play this "
                                        r"file with `tournament league FILE`"):
        load_config(path)
