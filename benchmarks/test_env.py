"""Environment throughput (issue target: at least 5,000 steps per second on thesis-300 with
random legal actions, simple engine; the Cornell engine, ten substeps a period, is measured
beside it)."""

from __future__ import annotations

import numpy as np
import pytest

from tournament.rl.env import RoboFlagParallelEnv, RoboFlagTeamEnv


def _random_actions(rng, obs):
    out = {}
    for name, o in obs.items():
        legal = np.flatnonzero(o["action_mask"])
        out[name] = int(legal[rng.integers(len(legal))])
    return out


@pytest.mark.parametrize("engine", ["simple", "cornell:latency=0.5"])
def test_parallel_env_steps_per_second(benchmark, engine):
    """Both teams' six agents with random legal actions; resets counted as the steps they end."""
    env = RoboFlagParallelEnv("thesis-300", engine=engine)
    rng = np.random.default_rng(0)
    state = {"obs": env.reset(seed=0)[0], "seed": 0}

    def step():
        if not env.agents:
            state["seed"] += 1
            state["obs"] = env.reset(seed=state["seed"])[0]
        state["obs"] = env.step(_random_actions(rng, state["obs"]))[0]

    benchmark(step)
    benchmark.extra_info["steps_per_s"] = round(1.0 / benchmark.stats.stats.median)


def test_team_env_steps_per_second_against_scripted(benchmark):
    """Three defenders with random legal actions against the scripted attackers inside."""
    env = RoboFlagTeamEnv("thesis-300", "defender", opponent="scripted")
    rng = np.random.default_rng(0)
    state = {"obs": env.reset(seed=0)[0], "done": False, "seed": 0}

    def step():
        if state["done"]:
            state["seed"] += 1
            state["obs"] = env.reset(seed=state["seed"])[0]
        masks = state["obs"]["action_mask"]
        action = [int(rng.choice(np.flatnonzero(m))) for m in masks]
        obs, _, terminated, truncated, _ = env.step(action)
        state.update(obs=obs, done=terminated or truncated)

    benchmark(step)
    benchmark.extra_info["steps_per_s"] = round(1.0 / benchmark.stats.stats.median)
