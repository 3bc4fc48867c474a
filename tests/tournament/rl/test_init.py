"""The public learning module: Gymnasium finds the environments, a missing extra is named."""

from __future__ import annotations

import subprocess
import sys

import gymnasium

import tournament.rl


def test_importing_the_module_registers_the_team_environment():
    assert tournament.rl.TEAM_ENV_ID in gymnasium.registry
    env = gymnasium.make(tournament.rl.TEAM_ENV_ID, arena="small")
    obs, _ = env.reset(seed=1)
    assert obs["action_mask"].shape[0] == env.action_space.shape[0]
    tournament.rl.register_envs()  # the entry point's target: registering again is harmless


def test_gymnasium_alone_makes_it_by_its_module_qualified_id():
    code = ("import gymnasium\n"
            "env = gymnasium.make('tournament.rl:tournament/RoboFlagTeam-v0', arena='small')\n"
            "print(type(env.unwrapped).__name__)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60).stdout
    assert out.strip() == "RoboFlagTeamEnv"
