"""A match played step by step from outside: the core of the environments.

Either engine: the simple engine's rules (``tournament.game.rules``) or the Cornell engine's arbiter
(``tournament.play.cornell.CornellMatch``: latency, drops, continuous motion; each team then sees
the newest state that reached it). Both teams' observations are made as in tournaments, and
optionally one team is played by a strategy in a seat of its own (``tournament.play.seats``), so it
gets a replica of the arena and its answers are validated like in any match.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tournament.game.arena import Arena
from tournament.game.engine_options import CornellOptions, engine_from_spec
from tournament.game.moves import resolve_clashes
from tournament.game.rules import ACTIVE, GameState
from tournament.game.team import Team
from tournament.play.cornell import CornellMatch
from tournament.play.seats import Clock, Recipe, make_seat
from tournament.play.simple import DEFAULT_TIME_LIMIT, start_match
from tournament.play.strategy import Observation, observe
from tournament.rl.encoding import destinations, encode, unit_masks

REWARD = {"interception": {Team.DEFENDER: 1.0, Team.ATTACKER: -1.0},
          "infiltration": {Team.DEFENDER: -1.0, Team.ATTACKER: 1.0}}
"""Each team's reward per event: zero-sum, +1 for the team an event favours."""


class SteppedMatch:
    """One match at a time: ``reset`` from a seed, ``step`` with the learning teams' actions.

    ``engine``: ``simple`` or ``cornell`` with its options (``cornell:latency=0.5``, or a
    table with ``kind``). ``opponent``: a strategy (or recipe) that plays ``opponent_team``
    inside the match; None: both teams are played from outside.
    """

    def __init__(self, arena: Arena, *, engine: str | dict[str, Any] | None = "simple",
                 max_steps: int | None = None, opponent: Any = None,
                 opponent_team: Team | None = None) -> None:
        self.arena = arena
        self.engine, params = engine_from_spec(engine)
        self.options = CornellOptions(**params) if self.engine == "cornell" else None
        self.cornell: CornellMatch | None = None
        self._seen: dict[Team, Observation] = {}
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
        if self.options is not None:
            self.cornell = CornellMatch(self.arena, begin, self.options,
                                        keep_trajectories=False)
            self._seen = self.cornell.observe()
        if self.opponent is not None:
            team = self.opponent_team
            # The opponent sits where it would in a tournament: a plugin in the sandbox.
            self._seat = make_seat(self.opponent, team, "auto", Clock(DEFAULT_TIME_LIMIT))
            rng = begin.defender_rng if team is Team.DEFENDER else begin.attacker_rng
            self._seat.start(self.arena, rng, None)

    def close(self) -> None:
        """Release the opponent's seat."""
        if self._seat is not None:
            self._seat.close()
            self._seat = None

    @property
    def step_count(self) -> int:
        """Steps (planning periods) played."""
        return self.cornell.step if self.cornell is not None else self.state.step

    @property
    def events(self) -> list:
        """The match's interceptions and infiltrations so far."""
        return self.cornell.events if self.cornell is not None else self.state.events

    def observation(self, team: Team) -> Observation:
        """What ``team`` sees now, as in a tournament match (on the Cornell engine: the newest
        state that has reached it)."""
        if self.cornell is not None:
            return self._seen[team]
        s = self.state
        d_on = np.ones(len(s.defenders), dtype=bool)
        if team is Team.DEFENDER:
            return observe(s.step, s.defenders, d_on, s.attackers, s.active,
                           self.prev[Team.ATTACKER], self.prev[Team.DEFENDER])
        return observe(s.step, s.attackers, s.active, s.defenders, d_on,
                       self.prev[Team.DEFENDER], self.prev[Team.ATTACKER])

    @staticmethod
    def masks(arena: Arena, team: Team, own: np.ndarray, active: np.ndarray) -> np.ndarray:
        """The units' action masks; a unit out of play can only stay (``unit_masks``)."""
        return unit_masks(arena, team, own, active)

    def encoded(self, team: Team) -> tuple[np.ndarray, np.ndarray]:
        """(observation vectors, action masks) of the team's units."""
        obs = self.observation(team)
        return (encode(self.arena, obs, self.max_steps),
                self.masks(self.arena, team, obs.own, obs.own_active))

    def _orders(self, team: Team, own: np.ndarray, active: np.ndarray | None,
                actions: np.ndarray) -> np.ndarray:
        wanted = destinations(self.arena, team, own, actions)
        return resolve_clashes(own, wanted, active)

    def step(self, actions: dict[Team, np.ndarray]) -> dict[Team, float]:
        """Advance one step; ``actions[team]`` one action per unit of each free team. Illegal
        actions stay, and of units ordered into one sector the one already there, else the
        lowest-numbered, gets it (``resolve_clashes``). Returns each team's reward."""
        if self.cornell is not None:
            events = self._cornell_step(actions)
        else:
            events = self._simple_step(actions)
        reward = {Team.DEFENDER: 0.0, Team.ATTACKER: 0.0}
        for e in events:
            for team, r in REWARD[e.kind].items():
                reward[team] += r
        return reward

    def _simple_step(self, actions: dict[Team, np.ndarray]) -> list:
        s = self.state
        orders = {}
        for team in self.free_teams:
            own = s.defenders if team is Team.DEFENDER else s.attackers
            orders[team] = self._orders(team, own, None if team is Team.DEFENDER else s.active,
                                        actions[team])
        if self._seat is not None:
            orders[self.opponent_team] = self._seat.step(self.observation(self.opponent_team))[0]
        self.prev = {Team.DEFENDER: s.defenders, Team.ATTACKER: s.attackers}
        events = s.advance(orders[Team.DEFENDER], orders[Team.ATTACKER])
        self.path.append((s.defenders.tolist(), s.attackers.tolist()))
        return events

    def _cornell_step(self, actions: dict[Team, np.ndarray]) -> list:
        match = self.cornell
        for team in Team:  # in the engine's order: defenders first
            seen = self._seen[team]
            if team in self.free_teams:
                active = None if team is Team.DEFENDER else seen.own_active
                match.order(team, self._orders(team, seen.own, active, actions[team]))
            else:
                match.order(team, self._seat.step(seen)[0])
        events = match.advance()
        self.path.append((match.d_path[-1], match.a_path[-1]))
        if not self.over and not self.truncated:
            self._seen = match.observe()
        return events

    @property
    def over(self) -> bool:
        """No attacker is active."""
        return bool(self.cornell.over if self.cornell is not None else self.state.over)

    @property
    def truncated(self) -> bool:
        """The match reached its step limit with attackers still active."""
        return not self.over and self.step_count >= self.max_steps

    def attacker_done(self) -> np.ndarray:
        """Which attackers are out of play."""
        status = self.cornell.status if self.cornell is not None else self.state.status
        return status != ACTIVE
