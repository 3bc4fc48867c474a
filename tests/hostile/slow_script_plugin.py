"""A one-file plugin for the oracle's tests: an attacker slow to tell its script."""

from __future__ import annotations

import time

import numpy as np

from tournament import Observation, Strategy, Team, hookimpl


class SlowScript(Strategy):
    """Attacker that stays; asked for its script, it takes ``seconds`` (under its own time
    limit) to answer it."""

    name = "test-slow-script"
    teams = (Team.ATTACKER,)

    def __init__(self, seconds: float = 1.0) -> None:
        self.seconds = seconds

    def step(self, obs: Observation):
        return obs.own

    def script(self, obs: Observation, horizon: int):
        time.sleep(self.seconds)
        return np.tile(obs.own, (horizon, 1))


@hookimpl
def register_strategies(register):
    register(SlowScript)
