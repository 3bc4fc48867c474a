"""The simple engine: the rules of the sector grid (docs/game.md), every team seeing the true
state of the step it plans."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from tournament.choices import DEFAULT_TIME_LIMIT, MATCH_BUDGET
from tournament.game.arena import Arena
from tournament.game.record import MatchRecord
from tournament.game.rules import Event, GameState, IllegalMove
from tournament.game.team import Team
from tournament.play.loop import MatchStart, play_on
from tournament.play.seats import DEFAULT_MEMORY_LIMIT, Recipe, StrategyFailed
from tournament.play.strategy import Observation, Strategy, observe_both


class SimpleMatch:
    """One match on the simple engine (``tournament.play.loop.Match``): both teams' orders are
    checked together when the step is played, the defender's first."""

    kind: ClassVar[str] = "simple"

    def __init__(self, arena: Arena, begin: MatchStart) -> None:
        self.state = GameState(arena, begin.defenders, begin.attackers)
        self.defender_positions = [self.state.defenders.tolist()]
        self.attacker_positions = [self.state.attackers.tolist()]
        self._prev = {Team.DEFENDER: self.state.defenders, Team.ATTACKER: self.state.attackers}
        self._orders: dict[Team, Any] = {}
        self._all_on = np.ones(len(self.state.defenders), dtype=bool)  # observe copies it

    @classmethod
    def start(cls, arena: Arena, begin: MatchStart, params: Mapping[str, Any], *,
              keep_trajectories: bool = True) -> SimpleMatch:
        """The match before its first step (the simple engine takes no options)."""
        return cls(arena, begin)

    @property
    def step(self) -> int:
        """Steps played."""
        return self.state.step

    @property
    def status(self) -> np.ndarray:
        """Each attacker's state."""
        return self.state.status

    @property
    def events(self) -> list[Event]:
        """Interceptions and infiltrations so far."""
        return self.state.events

    @property
    def over(self) -> bool:
        """No attacker is active."""
        return self.state.over

    def observe(self) -> dict[Team, Observation]:
        """What each team sees: the positions now and one step earlier."""
        s, prev = self.state, self._prev
        seen = observe_both(s.step, s.defenders, self._all_on, s.attackers, s.active,
                            prev[Team.DEFENDER], prev[Team.ATTACKER])
        return {Team.DEFENDER: seen[0], Team.ATTACKER: seen[1]}

    final_view = observe  # the true state, as in every step

    def order(self, team: Team, destinations: Any) -> None:
        """Keep the team's orders; ``advance`` checks them."""
        self._orders[team] = destinations

    def advance(self) -> list[Event]:
        """Check both teams' orders, move everyone at once and apply the rules; an illegal
        order ends the match (``StrategyFailed``)."""
        s = self.state
        self._prev = {Team.DEFENDER: s.defenders, Team.ATTACKER: s.attackers}
        try:
            events = s.advance(self._orders[Team.DEFENDER], self._orders[Team.ATTACKER])
        except IllegalMove as exc:
            raise StrategyFailed(exc.team, "illegal_move", f"{exc.team.value}: {exc}") from None
        self._orders = {}
        self.defender_positions.append(s.defenders.tolist())
        self.attacker_positions.append(s.attackers.tolist())
        return events

    def record(self) -> dict[str, Any]:
        """The engine's fields of the record."""
        return {"engine": self.kind, "steps": self.state.step,
                "defender_positions": self.defender_positions,
                "attacker_positions": self.attacker_positions,
                "events": list(self.state.events), "extra": {}}


def play_match(
    arena: Arena,
    defender: Strategy | Recipe,
    attacker: Strategy | Recipe,
    seed: int,
    *,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    max_steps: int | None = None,
    isolation: str = "none",
    memory_limit: int | None = DEFAULT_MEMORY_LIMIT,
    match_budget: float | None = MATCH_BUDGET,
) -> MatchRecord:
    """Play one match on the simple engine and return its record (``play_on`` with
    ``SimpleMatch``); a failing strategy ends it, never the caller."""
    return play_on(SimpleMatch, arena, defender, attacker, seed, time_limit=time_limit,
                   max_steps=max_steps, isolation=isolation, memory_limit=memory_limit,
                   match_budget=match_budget)
