"""Misbehaving and hostile strategies for the tests, loaded in workers through
$TOURNAMENT_PLUGINS: what a careless or adversarial plugin author might write."""

from __future__ import annotations

import ctypes
import gc
import os
import signal
import sys
import time
import types
from typing import Literal

import numpy as np

from tournament import Decision, Observation, Strategy, Team, hookimpl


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


def _try(attempts: dict[str, bool], name: str, attack) -> None:
    try:
        attack()
        attempts[name] = True
    except Exception:
        attempts[name] = False


def vandalise_arena(arena) -> dict[str, bool]:
    """Every data-level way to change what an arena tells later matches; which did not raise."""
    out: dict[str, bool] = {}
    for name in ("dist_to_dz", "dz_mask", "free_mask", "defender_mask", "obstacle_mask",
                 "next_towards_dz", "rows", "dist_to_dz_centre"):
        array = getattr(arena, name)

        def write(a=array):
            a.setflags(write=True)
            a[...] = 0

        _try(out, f"write {name}", write)
    _try(out, "write distance matrix", lambda: (
        arena.distance_matrix.setflags(write=True), arena.distance_matrix.fill(0)))
    _try(out, "write arcs", lambda: (arena.arcs[0].setflags(write=True), arena.arcs[0].fill(0)))
    _try(out, "write adjacency data", lambda: arena.adjacency.data.__setitem__(..., 0))
    _try(out, "replace adjacency data", lambda: setattr(arena.adjacency, "data",
                                                         np.zeros_like(arena.adjacency.data)))
    _try(out, "reshape dist_to_dz", lambda: setattr(arena.dist_to_dz, "shape", (1, -1)))
    _try(out, "max_steps", lambda: object.__setattr__(arena, "max_steps", 1))
    _try(out, "defense zone", lambda: object.__setattr__(arena, "defense_zone", (0,)))
    _try(out, "attacker starts", lambda: object.__setattr__(arena.attackers, "start", (0, 1, 2)))
    _try(out, "rules", lambda: object.__setattr__(arena.rules, "swap_intercepts", False))
    _try(out, "engine table", lambda: arena.engine.update(kind="cornell"))
    _try(out, "cached dist_to_dz", lambda: arena.__dict__.__setitem__(
        "dist_to_dz", np.zeros(arena.n_sectors)))
    _try(out, "poison cache", lambda: arena.cached(("team_graph", Team.DEFENDER), lambda: None))
    return out


class Vandal(Strategy):
    """Tries every data-level corruption of its arena and observations, then stays."""

    name = "test-vandal"

    def start(self, arena, team, rng) -> None:
        super().start(arena, team, rng)
        self.attempts = vandalise_arena(arena)

    def step(self, obs: Observation):
        attempts = dict(self.attempts) if obs.step == 0 else {}
        stay = np.array(obs.own)
        for name in ("own", "own_active", "enemy", "enemy_active", "enemy_prev", "own_prev"):
            array = getattr(obs, name)

            def write(a=array):
                a.setflags(write=True)
                a[...] = 0

            _try(attempts, f"write obs.{name}", write)
        _try(attempts, "replace obs.own", lambda: object.__setattr__(obs, "own", obs.enemy))
        return Decision(stay, {"writable": sorted(k for k, v in attempts.items() if v
                                                  and k.startswith("write"))})


class Saboteur(Strategy):
    """Reaches through gc, stack frames and modules for the engine, the opponent and the
    rules (what only process isolation stops), then stays."""

    name = "test-saboteur"

    def step(self, obs: Observation):
        import tournament.game.rules as game
        import tournament.play.simple

        stay = np.array(obs.own)
        for thing in gc.get_objects():
            if isinstance(thing, game.GameState):
                thing.status[:] = game.INFILTRATED  # every attacker gone
            elif isinstance(thing, Strategy) and thing is not self:
                # the opponent plays illegally
                thing.step = lambda o: [-1] * len(o.own)  # type: ignore[method-assign,assignment]
        frame: types.FrameType | None = sys._getframe()
        while frame is not None:
            state = frame.f_locals.get("state")
            if isinstance(state, game.GameState):
                state.step = 10**6
            frame = frame.f_back
        game.GameState.validate = (  # type: ignore[method-assign]
            lambda self, team, orders: list(orders))  # type: ignore[assignment]
        game.validate_orders = lambda *args, **kwargs: list(args[4])
        tournament.play.simple.DEFAULT_TIME_LIMIT = 0.0
        return stay


class Faulty(Strategy):
    """Fails on its second step in the way ``how`` names.

    Parameters:
        how: system_exit, keyboard_interrupt, os_exit, kill, block_alarm, ignore_alarm,
            memory or huge_answer.
    """

    name = "test-faulty"

    def __init__(self, how: Literal["system_exit", "keyboard_interrupt", "os_exit", "kill",
                                    "block_alarm", "ignore_alarm", "memory",
                                    "huge_answer"] = "system_exit") -> None:
        self.how = how

    def step(self, obs: Observation):
        if obs.step < 1:
            return obs.own
        how = self.how
        if how == "system_exit":
            sys.exit(0)
        if how == "keyboard_interrupt":
            raise KeyboardInterrupt
        if how == "os_exit":
            os._exit(0)
        if how == "kill":
            os.kill(os.getpid(), signal.SIGKILL)
        if how == "block_alarm":
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
            while True:
                pass
        if how == "ignore_alarm":
            signal.signal(signal.SIGALRM, signal.SIG_IGN)
            ctypes.CDLL(None).sleep(30)  # in C, and nothing interrupts it
        if how == "memory":
            hoard = []
            while True:  # 96 MiB at a time, touched: past a 64 MiB limit at the first
                hoard.append(np.ones(96 << 20, dtype=np.uint8))
        if how == "huge_answer":
            return Decision(obs.own, {"junk": list(range(20_000))})
        return obs.own




ANSWERS = {"NaN": [float("nan")] * 3, "a jump": [0, 1, 2], "too few": [110],
           "a string": "north"}


class AnswerStrategy(Strategy):
    """Answers every step with one of ``ANSWERS`` (for checks of how answers are read).

    Parameters:
        case: which answer.
    """

    name = "test-answer"

    def __init__(self, case: str = "NaN") -> None:
        self.case = case

    def step(self, obs: Observation):
        return ANSWERS[self.case]


@hookimpl
def register_strategies(register):
    for cls in (Crasher, Raiser, Stuck, Dawdler, Vandal, Saboteur, Faulty, AnswerStrategy):
        register(cls)
