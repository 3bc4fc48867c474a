"""A match played step by step from outside: the core of the environments.

Either engine, through the match protocol every engine implements
(``tournament.play.loop.Match``): the simple engine's rules, or the Cornell engine's arbiter
(latency, drops, continuous motion; each team then sees the newest state that reached it).
Both teams' observations are made as in tournaments, and optionally one team is played by a
strategy in a seat of its own (``tournament.play.seats``), so it gets a replica of the arena
and its answers are checked as in any match.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tournament.choices import DEFAULT_TIME_LIMIT
from tournament.game.arena import Arena
from tournament.game.engine_options import engine_from_spec
from tournament.game.moves import resolve_clashes
from tournament.game.rules import ACTIVE, Event
from tournament.game.team import Team
from tournament.play.encoding import destinations, encode, unit_masks
from tournament.play.engines import ENGINES
from tournament.play.loop import TEAMS, Match, start_match
from tournament.play.seats import Clock, Recipe, Seat, StrategyFailed, make_seat
from tournament.play.strategy import Observation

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
        self.engine, self.params = engine_from_spec(engine)
        self.max_steps = arena.max_steps if max_steps is None else int(max_steps)
        self.opponent = None if opponent is None else (
            opponent if isinstance(opponent, Recipe) else Recipe.of(opponent))
        self.opponent_team = opponent_team
        self.current: Match | None = None
        """The match in progress (None before the first ``reset``)."""
        self._seen: dict[Team, Observation] = {}
        self._seat: Seat | None = None
        self.fault: StrategyFailed | None = None
        """The opponent's fault that ended the match (None while it plays by the rules)."""
        self._pending: StrategyFailed | None = None

    @property
    def free_teams(self) -> tuple[Team, ...]:
        """The teams whose units are played from outside."""
        return tuple(t for t in TEAMS if t is not self.opponent_team)

    def reset(self, seed: int) -> None:
        """Start a match from ``seed`` (starts and the opponent's generator as in tournaments)."""
        begin = start_match(self.arena, int(seed), self.max_steps)
        self.close()
        self.fault = self._pending = None
        self.current = ENGINES[self.engine].start(self.arena, begin, self.params,
                                                  keep_trajectories=False)
        self._seen = self.current.observe()
        if self.opponent is not None and self.opponent_team is not None:
            team = self.opponent_team
            # The opponent sits where it would in a tournament: a plugin in the sandbox.
            self._seat = make_seat(self.opponent, team, "auto", Clock(DEFAULT_TIME_LIMIT))
            rng = begin.defender_rng if team is Team.DEFENDER else begin.attacker_rng
            try:
                self._seat.start(self.arena, rng, None)
            except StrategyFailed as failure:  # it forfeits at the first step
                self._pending = failure

    def close(self) -> None:
        """Release the opponent's seat."""
        if self._seat is not None:
            self._seat.close()
            self._seat = None

    def _match(self) -> Match:
        if self.current is None:
            raise RuntimeError("the match has not started: call reset first")
        return self.current

    @property
    def step_count(self) -> int:
        """Steps (planning periods) played."""
        return self._match().step

    @property
    def events(self) -> list[Event]:
        """The match's interceptions and infiltrations so far."""
        return self._match().events

    @property
    def path(self) -> list[tuple[list[int], list[int]]]:
        """Both teams' sectors at the start and after every step."""
        if self.current is None:
            return []
        return list(zip(self.current.defender_positions, self.current.attacker_positions,
                        strict=True))

    def observation(self, team: Team) -> Observation:
        """What ``team`` sees now, as in a tournament match (on the Cornell engine: the newest
        state that has reached it)."""
        return self._seen[team]

    def encoded(self, team: Team) -> tuple[np.ndarray, np.ndarray]:
        """(observation vectors, action masks) of the team's units."""
        obs = self.observation(team)
        return (encode(self.arena, obs, self.max_steps),
                unit_masks(self.arena, team, obs.own, obs.own_active))

    def _orders(self, team: Team, seen: Observation, actions: np.ndarray) -> np.ndarray:
        wanted = destinations(self.arena, team, seen.own, actions)
        return resolve_clashes(seen.own, wanted,
                               None if team is Team.DEFENDER else seen.own_active)

    def step(self, actions: dict[Team, np.ndarray]) -> dict[Team, float]:
        """Advance one step; ``actions[team]`` one action per unit of each free team. Illegal
        actions stay, and of units ordered into one sector the one already there, else the
        lowest-numbered, gets it (``resolve_clashes``). Returns each team's reward. An
        opponent's fault (an exception, a timeout, an illegal move, its process gone) ends the
        match by the forfeit rule, as in a tournament: every attacker still active counts as
        an infiltration against a defender at fault, as intercepted for an attacker at fault
        (``fault`` holds it)."""
        match = self._match()
        if self.fault is not None:
            raise RuntimeError("the match has ended (its opponent's fault): call reset")
        if self._pending is not None:
            return self._forfeit(self._pending)
        for team in TEAMS:
            seen = self._seen[team]
            if team in self.free_teams:
                match.order(team, self._orders(team, seen, actions[team]))
            elif self._seat is not None:
                try:
                    match.order(team, self._seat.step(seen)[0])
                except StrategyFailed as failure:
                    return self._forfeit(failure)
        events = match.advance()
        self._seen = (match.final_view() if self.over or self.truncated
                      else match.observe())
        reward = {Team.DEFENDER: 0.0, Team.ATTACKER: 0.0}
        for e in events:
            for team, r in REWARD[e.kind].items():
                reward[team] += r
        return reward

    def _forfeit(self, failure: StrategyFailed) -> dict[Team, float]:
        """End the match by the opponent's fault: each team's reward by the forfeit rule."""
        self.fault, self._pending = failure, None
        self.close()
        active = int((self._match().status == ACTIVE).sum())
        kind = "infiltration" if failure.team is Team.DEFENDER else "interception"
        return {team: r * active for team, r in REWARD[kind].items()}

    @property
    def over(self) -> bool:
        """No attacker is active, or the opponent's fault ended the match."""
        return self.fault is not None or bool(self._match().over)

    @property
    def truncated(self) -> bool:
        """The match reached its step limit with attackers still active."""
        return not self.over and self.step_count >= self.max_steps

    def attacker_done(self) -> np.ndarray:
        """Which attackers are out of play (every one, after the opponent's fault)."""
        done = self._match().status != ACTIVE
        return np.ones_like(done) if self.fault is not None else done
