"""The environments pass PettingZoo's and Gymnasium's own checks and play the tournament's
game."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

from tournament.game.team import Team
from tournament.rl.encoding import destinations
from tournament.rl.env import RoboFlagParallelEnv, RoboFlagTeamEnv


@pytest.mark.parametrize("arena", ["small", "thesis-300", "walls-300"])
def test_parallel_env_passes_pettingzoo_api_test(arena):
    parallel_api_test(RoboFlagParallelEnv(arena), num_cycles=200)


def test_parallel_env_with_a_strategy_inside_passes_the_api_test():
    env = RoboFlagParallelEnv("small", opponent="assign", opponent_team="defender")
    assert all(a.startswith("attacker") for a in env.possible_agents)
    parallel_api_test(env, num_cycles=200)


def test_parallel_env_on_the_cornell_engine_passes_the_api_test():
    env = RoboFlagParallelEnv("small", engine="cornell:latency=0.5,jitter=0.3,drop=0.1")
    parallel_api_test(env, num_cycles=200)


def test_parallel_env_is_seeded():
    parallel_seed_test(lambda: RoboFlagParallelEnv("small"), num_cycles=50)


@pytest.mark.parametrize("team", ["defender", "attacker"])
@pytest.mark.parametrize("engine", ["simple", "cornell:latency=0.5"])
def test_team_env_passes_gymnasium_check_env(team, engine):
    check_env(RoboFlagTeamEnv("small", team, engine=engine), skip_render_check=False)


@pytest.mark.parametrize("engine", ["cornell:latency=0.5,jitter=0.4,drop=0.1",
                                    {"kind": "cornell", "bandwidth": 1, "latency": 1.0}])
def test_on_the_cornell_engine_reset_plays_the_engines_match_of_that_seed(strategies, arenas,
                                                                         engine):
    from tournament.game.engine_options import CornellOptions, engine_from_spec
    from tournament.play.cornell import play_cornell

    arena = arenas.get("thesis-300")
    options = CornellOptions(**engine_from_spec(engine)[1])
    for seed in (2, 5):
        record = play_cornell(arena, strategies.create("stay"), strategies.create("scripted"),
                              seed, options, time_limit=None)
        env = RoboFlagTeamEnv(arena, "defender", opponent="scripted", engine=engine)
        env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(np.zeros(arena.defenders.count, int))
            total += reward
            done = terminated or truncated
        assert [p[1] for p in env.match.path] == record.attacker_positions
        assert env.match.events == record.events and env.match.step_count == record.steps
        infiltrations = sum(e.kind == "infiltration" for e in record.events)
        assert total == len(record.events) - 2 * infiltrations


def test_an_unknown_engine_is_refused():
    from tournament.errors import SpecError

    with pytest.raises(SpecError, match="unknown engine 'warp'"):
        RoboFlagTeamEnv("small", engine="warp")
    with pytest.raises(SpecError, match="latency"):
        RoboFlagParallelEnv("small", engine="cornell:latency=-1")


def test_reset_plays_the_tournament_match_of_that_seed(strategies, arenas):
    """A team env whose agent copies a strategy's moves plays that strategy's match."""
    from tournament.play.simple import play_match

    arena = arenas.get("thesis-300")
    record = play_match(arena, strategies.create("stay"), strategies.create("scripted"), 5)
    env = RoboFlagTeamEnv(arena, "defender", opponent="scripted")
    env.reset(seed=5)
    total, steps = 0.0, 0
    done = False
    while not done:
        _, reward, terminated, truncated, _ = env.step(np.zeros(arena.defenders.count, int))
        total += reward
        steps += 1
        done = terminated or truncated
    assert env.match.path[-1][1] == record.attacker_positions[-1]
    assert steps == record.steps
    infiltrations = sum(e.kind == "infiltration" for e in record.events)
    interceptions = sum(e.kind == "interception" for e in record.events)
    assert total == interceptions - infiltrations


def test_masks_allow_exactly_the_legal_moves(arenas):
    arena = arenas.get("walls-300")
    env = RoboFlagParallelEnv(arena)
    obs, _ = env.reset(seed=3)
    for name, o in obs.items():
        team = Team(name.split("_")[0])
        unit = int(name.rsplit("_", 1)[1])
        defenders, attackers = env.match.path[-1]
        here = (defenders if team is Team.DEFENDER else attackers)[unit]
        for action, legal in enumerate(o["action_mask"]):
            dest = destinations(arena, team, np.array([here]), np.array([action]))[0]
            moved = dest != here
            assert bool(legal) == (action == 0 or moved)


def test_render_draws_the_board():
    env = RoboFlagParallelEnv("small", render_mode="ansi")
    env.reset(seed=0)
    text = env.render()
    assert "D0" in text and "A0" in text and "[]" in text


@pytest.mark.parametrize(("action", "message"), [
    ([0], r"one action per unit \(3\) expected, not an array of shape \(1,\)"),
    ([0, 0, 0, 0], r"one action per unit \(3\)"),
    ([0, 9, 0], r"actions must be from 0 to 8, not \[0, 9, 0\]"),
    ([-1, 0, 0], r"actions must be from 0 to 8"),
    ([0.5, 0, 0], r"actions must be whole numbers"),
    ([np.nan, 0, 0], r"actions must be whole numbers"),
    (None, r"one action per unit"),
])
def test_team_env_refuses_an_action_that_is_not_a_move_per_unit(action, message):
    env = RoboFlagTeamEnv("thesis-300", "defender")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action: " + message):
        env.step(action)
    env.step(np.array([0, 1, 2], dtype=np.int32))  # any integer dtype, in range, is taken
    env.step([0.0, 1.0, 2.0])


def test_parallel_env_refuses_unknown_agents_and_actions_out_of_range():
    env = RoboFlagParallelEnv("small")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"unknown agent 'nobody' \(agents: defender_0"):
        env.step({"nobody": 0})
    with pytest.raises(ValueError, match=r"actions\['defender_1'\]: actions must be from 0 to 8"):
        env.step({"defender_0": 0, "defender_1": 9})
    with pytest.raises(ValueError, match=r"actions\['attacker_0'\]: .* whole numbers"):
        env.step({"attacker_0": "north"})
    env.step({"defender_0": np.int64(1)})  # and a missing agent stays
