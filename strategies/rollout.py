"""A match played forward by a defender against attackers whose planner it knows exactly."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tournament import Arena, Observation
from tournament.game.rules import GameState, IllegalMove
from tournament.play.strategy import observe

from .attacker_models import AttackerModels

Decide = Callable[[Observation, AttackerModels], np.ndarray]
"""A defender policy: the destinations for an observation, given the models' records."""


Step = tuple[list[np.ndarray | None] | None, np.ndarray, np.ndarray, np.ndarray, list]
"""One forecast step: the models' next sectors before it (None on the first), then the
defenders', the attackers' sectors and the attackers' flags after it, and its events."""


@dataclass
class Forecast:
    """The steps a forecast plays: each one's sectors after the move, what got in, what
    was stopped, and whether the match ends within it; it can be played on."""

    defenders: list[np.ndarray]
    attackers: list[np.ndarray]
    active: list[np.ndarray]
    infiltrated: list[tuple[int, int]]
    """(forecast step, attacker) of every infiltration, the first step being 0."""
    interceptions: int
    ends: bool
    foretold: list[list[np.ndarray | None]]
    """The models' next sectors at each step's sectors (what ``AttackerModels.update``
    computes there), for all but the last step."""
    more: Iterator[Step | None] | None = field(default=None, repr=False)
    """The match played on from the last step (None once it ends or cannot go on)."""

    def score(self) -> tuple[int, int, int]:
        """Fewer infiltrations first, then more interceptions, then a sooner end."""
        return len(self.infiltrated), -self.interceptions, len(self.defenders)

    def follows(self, obs: Observation) -> bool:
        """Whether the match has gone as the first forecast step said."""
        return bool(self.defenders) and (
            np.array_equal(obs.own, self.defenders[0])
            and np.array_equal(obs.enemy, self.attackers[0])
            and np.array_equal(obs.enemy_active, self.active[0]))

    def advanced(self) -> Forecast:
        """The forecast from its second step on (it plays on where this one would)."""
        return Forecast(self.defenders[1:], self.attackers[1:], self.active[1:],
                        [(i - 1, a) for i, a in self.infiltrated if i > 0],
                        self.interceptions, self.ends, self.foretold[1:], self.more)

    def extend(self, steps: int, give_up: int | None = None) -> bool:
        """Play up to ``steps`` more steps (fewer if the match ends); False if it cannot go
        on (an attacker no model foretells, an illegal move) or more than ``give_up`` got
        in."""
        for _ in range(steps):
            if self.more is None:
                return self.ends
            step: Any = next(self.more, False)
            if step is False:
                self.ends, self.more = True, None
                return True
            if step is None:
                self.more = None
                return False
            before, defenders, attackers, active, events = step
            if before is not None:
                self.foretold.append(before)
            for event in events:
                if event.kind == "interception":
                    self.interceptions += 1
                else:
                    self.infiltrated.append((len(self.defenders), event.attacker))
            self.defenders.append(defenders)
            self.attackers.append(attackers)
            self.active.append(active)
            if give_up is not None and len(self.infiltrated) > give_up:
                return False
        return True


def play_forward(arena: Arena, obs: Observation, models: AttackerModels, decide: Decide,
                 horizon: int, max_steps: int, give_up: int | None = None
                 ) -> Forecast | None:
    """Play up to ``horizon`` steps from ``obs`` with the defenders on ``decide`` and every
    active attacker on the LP model exact for it (``models`` is advanced; pass a fork).
    None if some attacker has no exact model, or once more than ``give_up`` got in."""
    forecast = Forecast([], [], [], [], 0, False, [],
                        _steps(arena, obs, models, decide, max_steps))
    return forecast if forecast.extend(horizon, give_up) else None


def _steps(arena: Arena, obs: Observation, models: AttackerModels, decide: Decide,
           max_steps: int) -> Iterator[Step | None]:
    """The match from ``obs`` on, one step at a time, until it ends (None: it cannot go on)."""
    state = GameState.resumed(arena, obs.own, obs.enemy, obs.enemy_active, obs.step)
    d_prev, a_prev = np.asarray(obs.own_prev), np.asarray(obs.enemy_prev)
    on = np.ones(len(obs.own), dtype=bool)
    view, before = obs, None
    while not state.over and state.step < max_steps:
        if state.step > obs.step:
            view = observe(state.step, state.defenders, on, state.attackers, state.active,
                           a_prev, d_prev)
            models.update(view)
            before = list(models.next)
        moves = models.forecast(view.enemy_active)
        if moves is None:
            yield None
            return
        orders = decide(view, models)
        d_prev, a_prev = state.defenders, state.attackers
        try:
            events = state.advance(orders, moves)
        except IllegalMove:
            yield None
            return
        yield before, state.defenders, state.attackers, state.active, events
