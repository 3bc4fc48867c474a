"""A match played forward by a defender against attackers whose planner it knows exactly."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tournament import Arena, Observation
from tournament.game import GameState, IllegalMove
from tournament.strategies.attacker_models import AttackerModels
from tournament.strategy import observe

Decide = Callable[[Observation, AttackerModels], np.ndarray]
"""A defender policy: the destinations for an observation, given the models' records."""


@dataclass
class Forecast:
    """The steps a forecast plays: each one's sectors after the move, what got in, what
    was stopped, and whether the match ends within it."""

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
        """The forecast from its second step on."""
        return Forecast(self.defenders[1:], self.attackers[1:], self.active[1:],
                        [(i - 1, a) for i, a in self.infiltrated if i > 0],
                        self.interceptions, self.ends, self.foretold[1:])


def play_forward(arena: Arena, obs: Observation, models: AttackerModels, decide: Decide,
                 horizon: int, max_steps: int, give_up: int | None = None
                 ) -> Forecast | None:
    """Play up to ``horizon`` steps from ``obs`` with the defenders on ``decide`` and every
    active attacker on the LP model exact for it (``models`` is advanced; pass a fork).
    None if some attacker has no exact model, or once more than ``give_up`` got in."""
    state = GameState.resumed(arena, obs.own, obs.enemy, obs.enemy_active, obs.step)
    d_prev, a_prev = np.asarray(obs.own_prev), np.asarray(obs.enemy_prev)
    on = np.ones(len(obs.own), dtype=bool)
    out = Forecast([], [], [], [], 0, False, [])
    view = obs
    for i in range(horizon):
        if state.over or state.step >= max_steps:
            out.ends = True
            break
        if i:
            view = observe(state.step, state.defenders, on, state.attackers, state.active,
                           a_prev, d_prev)
            models.update(view)
            out.foretold.append(list(models.next))
        moves = models.forecast(view.enemy_active)
        if moves is None:
            return None
        orders = decide(view, models)
        d_prev, a_prev = state.defenders, state.attackers
        try:
            events = state.advance(orders, moves)
        except IllegalMove:
            return None
        out.defenders.append(state.defenders)
        out.attackers.append(state.attackers)
        out.active.append(state.active)
        for event in events:
            if event.kind == "interception":
                out.interceptions += 1
            else:
                out.infiltrated.append((i, event.attacker))
        if give_up is not None and len(out.infiltrated) > give_up:
            return None
    else:
        out.ends = state.over or state.step >= max_steps
    return out
