"""A learning environment's opponent is a plugin like any other: its fault ends the episode
by the forfeit rule, never the learner's training loop."""

from __future__ import annotations

import pytest

from tournament.game.team import Team

pytest.importorskip("gymnasium")


def _episode(env):
    obs, _ = env.reset(seed=1)
    total = 0.0
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step(obs["action_mask"].argmax(axis=1))
        total += reward
        if terminated or truncated:
            return total, terminated, info
    raise AssertionError("the episode did not end")


@pytest.mark.parametrize("opponent", ["test-raiser", "test-faulty:how=os_exit"])
def test_a_defender_opponent_at_fault_forfeits_every_active_attacker(test_plugins, opponent):
    """It raised StrategyFailed out of ``env.step``: a plugin opponent could end any
    learner's training, and the attackers it failed against were scored nothing."""
    from tournament.rl.env import RoboFlagTeamEnv

    env = RoboFlagTeamEnv("small", "attacker", opponent=opponent)
    try:
        total, terminated, info = _episode(env)
        assert terminated and info["fault"]["team"] == "defender"
        assert total == env.arena.attackers.count  # each active attacker infiltrated
        with pytest.raises(RuntimeError, match="call reset"):
            env.step([0] * env.arena.attackers.count)
        _, terminated, _ = _episode(env)  # a new episode plays again
    finally:
        env.close()


def test_every_agent_of_a_parallel_env_ends_at_its_opponents_fault(test_plugins):
    from tournament.rl.env import RoboFlagParallelEnv

    env = RoboFlagParallelEnv("small", opponent="test-raiser", opponent_team=Team.DEFENDER)
    try:
        env.reset(seed=1)
        _, rewards, terminations, _, infos = env.step({a: 0 for a in env.agents})
        assert all(terminations.values()) and env.agents == []
        assert set(rewards.values()) == {float(env.arena.attackers.count)}
        assert all(i["fault"]["status"] == "strategy_error" for i in infos.values())
    finally:
        env.close()


def test_an_attacker_opponent_at_fault_has_every_active_attacker_intercepted(test_plugins):
    """The other side of the forfeit rule: a learning defender whose attacker opponent fails
    (here at its second step) is rewarded one interception per attacker still active."""
    from tournament.game.rules import ACTIVE
    from tournament.rl.env import RoboFlagTeamEnv

    env = RoboFlagTeamEnv("small", "defender", opponent="test-faulty:how=system_exit")
    try:
        obs, _ = env.reset(seed=1)
        for _ in range(10):
            active = int((env.match.current.status == ACTIVE).sum())
            obs, reward, terminated, truncated, info = env.step(
                obs["action_mask"].argmax(axis=1))
            if terminated or truncated:
                break
        assert terminated and info["fault"]["team"] == "attacker"
        assert reward == active > 0 and env.match.attacker_done().all()
    finally:
        env.close()
