"""Misbehaving strategies for runner tests, loaded in workers through $TOURNAMENT_PLUGINS."""

from __future__ import annotations

import os
import signal
import time

from tournament import Observation, Strategy, Team, hookimpl


class Crasher(Strategy):
    """Kills its own process on the second step."""

    name = "test-crasher"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        if obs.step == 1:
            os._exit(3)
        return obs.own


class Raiser(Strategy):
    """Raises on the first step."""

    name = "test-raiser"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        raise RuntimeError("planned failure")


class Stuck(Strategy):
    """Blocks the alarm signal and sleeps: only killing its worker stops it."""

    name = "test-stuck"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
        time.sleep(60)
        return obs.own


class Dawdler(Strategy):
    """Sleeps a little every step (so that a run lasts long enough to be killed)."""

    name = "test-dawdler"
    teams = (Team.DEFENDER,)

    def __init__(self, seconds: float = 0.02) -> None:
        self.seconds = seconds

    def step(self, obs: Observation):
        time.sleep(self.seconds)
        return obs.own


@hookimpl
def register_strategies(register):
    for cls in (Crasher, Raiser, Stuck, Dawdler):
        register(cls)
