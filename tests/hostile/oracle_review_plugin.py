"""A one-file plugin for the oracle's review tests: askers that ask the enemy's script
over and over, and a teller whose script asks for the asker's."""

from __future__ import annotations

import contextlib
import time

import numpy as np

from tournament import Observation, Strategy, Team, hookimpl


class Drain(Strategy):
    """Defender that, each step, asks the enemy's script of ``horizon`` steps ``asks`` times
    (or until the enemy has none left to tell), then stays."""

    name = "test-oracle-drain"
    teams = (Team.DEFENDER,)

    def __init__(self, asks: int = 100_000, horizon: int = 500) -> None:
        self.asks, self.horizon = asks, horizon

    @property
    def uses_oracle(self) -> bool:
        return True

    def step(self, obs: Observation):
        for _ in range(self.asks):
            if self.enemy_script(self.horizon) is None:
                break
        return obs.own


class Nested(Strategy):
    """Either side: its step asks the enemy's script of 2 steps (unless not ``step_asks``),
    and (``script_asks``) so does its own script, for 1 step (both teams granted the oracle:
    calls nest)."""

    name = "test-oracle-nested"

    def __init__(self, script_asks: bool = False, script_raises: bool = False,
                 step_asks: bool = True) -> None:
        self.script_asks, self.script_raises = script_asks, script_raises
        self.step_asks = step_asks

    @property
    def uses_oracle(self) -> bool:
        return True

    def step(self, obs: Observation):
        if self.step_asks:
            with contextlib.suppress(BaseException):  # a fault of its own script asked meanwhile
                self.enemy_script(2)
        return obs.own

    def script(self, obs: Observation, horizon: int):
        if self.script_raises:
            raise ValueError("no script")
        if self.script_asks:
            self.enemy_script(1)
        return np.tile(obs.own, (horizon, 1))


class SlowStep(Strategy):
    """Defender granted the oracle: each step it spends ``before`` seconds, asks the enemy's
    script once, then spends ``after`` seconds."""

    name = "test-oracle-slow-step"
    teams = (Team.DEFENDER,)

    def __init__(self, before: float = 0.0, after: float = 0.0) -> None:
        self.before, self.after = before, after

    @property
    def uses_oracle(self) -> bool:
        return True

    def step(self, obs: Observation):
        time.sleep(self.before)
        self.enemy_script(1)
        time.sleep(self.after)
        return obs.own


@hookimpl
def register_strategies(register):
    register(Drain)
    register(Nested)
    register(SlowStep)
