"""A match played step by step from outside: the core of the environments.

The simple engine's rules (``tournament.game``), both teams' observations made by the same
``observe`` as in tournaments, and optionally one team played by a strategy in a seat of its
own (``tournament.seats``), so it gets a replica of the arena and its answers are validated
like in any match.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tournament.arena import Arena
from tournament.engine import start_match
from tournament.game import ACTIVE, GameState
from tournament.moves import resolve_clashes
from tournament.rl.encoding import action_masks, destinations, encode
from tournament.seats import Clock, Recipe, make_seat
from tournament.strategy import Observation, Team, observe

REWARD = {"interception": {Team.DEFENDER: 1.0, Team.ATTACKER: -1.0},
          "infiltration": {Team.DEFENDER: -1.0, Team.ATTACKER: 1.0}}
"""Each team's reward per event: zero-sum, +1 for the team an event favours."""


class SteppedMatch:
    """One match at a time: ``reset`` from a seed, ``step`` with the learning teams' actions.

    ``opponent``: a strategy (or recipe) that plays ``opponent_team`` inside the match; None:
    both teams are played from outside.
    """

    def __init__(self, arena: Arena, *, max_steps: int | None = None,
                 opponent: Any = None, opponent_team: Team | None = None) -> None:
        self.arena = arena
        self.max_steps = arena.max_steps if max_steps is None else int(max_steps)
        self.opponent = None if opponent is None else (
            opponent if isinstance(opponent, Recipe) else Recipe.of(opponent))
        self.opponent_team = opponent_team
        self.state: GameState | None = None
        self.path: list[tuple[list[int], list[int]]] = []
        self._seat = None

    @property
    def free_teams(self) -> tuple[Team, ...]:
        """The teams whose units are played from outside."""
        return tuple(t for t in (Team.DEFENDER, Team.ATTACKER) if t is not self.opponent_team)

    def reset(self, seed: int) -> None:
        """Start a match from ``seed`` (starts and the opponent's generator as in tournaments)."""
        begin = start_match(self.arena, int(seed), self.max_steps)
        self.state = GameState(self.arena, begin.defenders, begin.attackers)
        self.prev = {Team.DEFENDER: self.state.defenders, Team.ATTACKER: self.state.attackers}
        self.path = [(self.state.defenders.tolist(), self.state.attackers.tolist())]
        self.close()
        if self.opponent is not None:
            team = self.opponent_team
            self._seat = make_seat(self.opponent, team, "none", Clock(None), None)
            rng = begin.defender_rng if team is Team.DEFENDER else begin.attacker_rng
            self._seat.start(self.arena, rng, None)

    def close(self) -> None:
        """Release the opponent's seat."""
        if self._seat is not None:
            self._seat.close()
            self._seat = None

    def observation(self, team: Team) -> Observation:
        """What ``team`` sees now, as in a tournament match."""
        s = self.state
        d_on = np.ones(len(s.defenders), dtype=bool)
        if team is Team.DEFENDER:
            return observe(s.step, s.defenders, d_on, s.attackers, s.active,
                           self.prev[Team.ATTACKER], self.prev[Team.DEFENDER])
        return observe(s.step, s.attackers, s.active, s.defenders, d_on,
                       self.prev[Team.DEFENDER], self.prev[Team.ATTACKER])

    @staticmethod
    def masks(arena: Arena, team: Team, own: np.ndarray, active: np.ndarray) -> np.ndarray:
        """The units' action masks; a unit out of play can only stay."""
        masks = action_masks(arena, team, own)
        out = ~np.asarray(active, dtype=bool)
        masks[out] = 0
        masks[out, 0] = 1
        return masks

    def encoded(self, team: Team) -> tuple[np.ndarray, np.ndarray]:
        """(observation vectors, action masks) of the team's units."""
        obs = self.observation(team)
        return (encode(self.arena, obs, self.max_steps),
                self.masks(self.arena, team, obs.own, obs.own_active))

    def step(self, actions: dict[Team, np.ndarray]) -> dict[Team, float]:
        """Advance one step; ``actions[team]`` one action per unit of each free team. Illegal
        actions stay, and of units ordered into one sector the one already there, else the
        lowest-numbered, gets it (``resolve_clashes``). Returns each team's reward."""
        s = self.state
        orders = {}
        for team in self.free_teams:
            own = s.defenders if team is Team.DEFENDER else s.attackers
            wanted = destinations(self.arena, team, own, actions[team])
            movable = None if team is Team.DEFENDER else s.active
            orders[team] = resolve_clashes(own, wanted, movable)
        if self._seat is not None:
            orders[self.opponent_team] = self._seat.step(self.observation(self.opponent_team))[0]
        self.prev = {Team.DEFENDER: s.defenders, Team.ATTACKER: s.attackers}
        events = s.advance(orders[Team.DEFENDER], orders[Team.ATTACKER])
        self.path.append((s.defenders.tolist(), s.attackers.tolist()))
        reward = {Team.DEFENDER: 0.0, Team.ATTACKER: 0.0}
        for e in events:
            for team, r in REWARD[e.kind].items():
                reward[team] += r
        return reward

    @property
    def over(self) -> bool:
        """No attacker is active."""
        return bool(self.state.over)

    @property
    def truncated(self) -> bool:
        """The match reached its step limit with attackers still active."""
        return not self.over and self.state.step >= self.max_steps

    def attacker_done(self) -> np.ndarray:
        """Which attackers are out of play."""
        return self.state.status != ACTIVE
