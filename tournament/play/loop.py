"""The match loop: the protocol every engine implements, and the one loop that drives an engine
with two strategies and builds the match's record.

An engine is one class that follows ``Match``: ``start`` makes a match from what its seed
gives (``start_match``); each period the driver asks it what each team sees (``observe``),
hands it each team's answer (``order``, the defender's first) and lets the period play out
(``advance``), until it is ``over`` or has played ``max_steps`` periods; then ``record`` gives
the engine's part of the record. ``play_on`` is the driver of tournaments (strategies in
seats, their wall times and figures, a fault ending the match); ``tournament.rl.match``
steps the same protocol for the learning environments.
"""

from __future__ import annotations

import functools
import hashlib
import platform
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

import tournament
from tournament.choices import DEFAULT_TIME_LIMIT, MATCH_BUDGET
from tournament.digests import distribution_version
from tournament.game.arena import Arena
from tournament.game.record import MatchRecord
from tournament.game.rules import Event
from tournament.game.team import Team
from tournament.play.seats import (
    DEFAULT_MEMORY_LIMIT,
    Clock,
    ProcessSeat,
    Recipe,
    StrategyFailed,
    make_seat,
)
from tournament.play.strategy import Observation, Strategy
from tournament.text import clean

TEAMS = (Team.DEFENDER, Team.ATTACKER)
"""The order in which teams observe, answer and are ordered in every period."""


@functools.cache
def versions() -> dict[str, str]:
    """Versions of the software that produced a record."""
    import scipy

    out = {
        "tournament": tournament.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }
    # OR-Tools solves every LP figure; the others shape what the tool does and shows.
    for dist in ("ortools", "pluggy", "rich", "matplotlib"):
        out[dist] = distribution_version(dist) or "not installed"
    return out


@dataclass(frozen=True)
class MatchStart:
    """What every engine derives from a match's seed before the first step."""

    seed: int
    max_steps: int
    defender_rng: np.random.Generator
    attacker_rng: np.random.Generator
    network_rng: np.random.Generator
    defenders: np.ndarray
    attackers: np.ndarray


def strategy_seed(seed: int, team: Team) -> int:
    """The seed of a team's strategy's generator: a one-way function of the match seed and
    the team, so that neither the match seed nor the enemy's draws can be recovered from the
    generator a strategy holds."""
    text = f"roboflag strategy|{int(seed)}|{team.value}".encode()
    return int.from_bytes(hashlib.blake2b(text, digest_size=16).digest(), "little")


def start_match(arena: Arena, seed: int, max_steps: int | None) -> MatchStart:
    """Check the seed and draw the starts and (for engines that have one) the network's
    generator from independent streams of it; each team's generator comes from
    ``strategy_seed``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
    # children 0 and 3 of SeedSequence(seed).spawn(4), made without the two unused ones
    starts, net_rng = (np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(i,)))
                       for i in (0, 3))
    d_rng, a_rng = (np.random.default_rng(strategy_seed(seed, t)) for t in TEAMS)
    return MatchStart(int(seed), arena.max_steps if max_steps is None else max_steps, d_rng,
                      a_rng, net_rng, arena.defenders.sample(starts),
                      arena.attackers.sample(starts))


class Match(Protocol):
    """One match on an engine, played a period at a time by a driver (``play_on``, or
    ``tournament.rl.match.SteppedMatch``)."""

    kind: ClassVar[str]
    """The engine's name, as specs and records call it."""

    @property
    def step(self) -> int:
        """Periods played."""
        ...

    @property
    def status(self) -> np.ndarray:
        """Each attacker's state (``tournament.game.rules``: ACTIVE, INTERCEPTED,
        INFILTRATED)."""
        ...

    @property
    def events(self) -> list[Event]:
        """Interceptions and infiltrations so far."""
        ...

    @property
    def defender_positions(self) -> list[list[int]]:
        """The sector of each defender at the start and after each period."""
        ...

    @property
    def attacker_positions(self) -> list[list[int]]:
        """The sector of each attacker at the start and after each period."""
        ...

    @classmethod
    def start(cls, arena: Arena, begin: MatchStart, params: Mapping[str, Any], *,
              keep_trajectories: bool = True) -> Match:
        """The match before its first period: ``params`` are the engine's options as
        ``tournament.game.engine_options.engine_from_spec`` checked them;
        ``keep_trajectories`` off leaves out what only a viewer reads."""
        ...

    @property
    def over(self) -> bool:
        """No attacker is active."""
        ...

    def observe(self) -> dict[Team, Observation]:
        """Start a period: what each team sees."""
        ...

    def final_view(self) -> dict[Team, Observation]:
        """What each team is left seeing when the match has ended (no period starts)."""
        ...

    def order(self, team: Team, destinations: Any) -> None:
        """The team's orders for this period (a rule broken: ``StrategyFailed``, here or in
        ``advance``)."""
        ...

    def advance(self) -> list[Event]:
        """Play the period out with the orders given; its events."""
        ...

    def record(self) -> dict[str, Any]:
        """The engine's fields of the match's record: ``engine``, ``steps``, both teams'
        positions, ``events`` and ``extra``."""
        ...


class Players:
    """Both teams' seats in one match: made, started, asked for moves, closed.

    Each team's strategy gets a replica of the arena and observations of its own. The enemy's
    script reaches a strategy only when its recipe is granted the oracle.
    """

    def __init__(self, defender: Strategy | Recipe, attacker: Strategy | Recipe, *,
                 time_limit: float | None, isolation: str = "none",
                 memory_limit: int | None = DEFAULT_MEMORY_LIMIT,
                 match_budget: float | None = MATCH_BUDGET) -> None:
        self.clock = Clock(time_limit, match_budget)
        recipes = {Team.DEFENDER: defender, Team.ATTACKER: attacker}
        self.seats = {
            team: make_seat(r if isinstance(r, Recipe) else Recipe.of(r), team, isolation,
                            self.clock, memory_limit)
            for team, r in recipes.items()
        }
        self.seen: dict[Team, Observation] = {}
        self.told: dict[tuple[Team, int], tuple[int, np.ndarray | None]] = {}
        """The enemy's script told to an asker this step, by (enemy, step): once a step."""

    def label(self, team: Team) -> str:
        """How the team's strategy is named in the record."""
        return self.seats[team].label

    @property
    def oracle(self) -> list[str]:
        """The teams granted the enemy's script."""
        return [t.value for t, seat in self.seats.items() if seat.granted]

    def __enter__(self) -> Players:
        self.clock.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            for seat in self.seats.values():
                seat.close()
        finally:
            self.clock.__exit__()

    def _script(self, enemy: Team, horizon: int) -> np.ndarray | None:
        """The enemy's script for the asker: told once a step, on the enemy's time; asked
        again in the step, the same answer (cut to the horizon asked; None past it), so an
        asker cannot spend the enemy's thinking time by asking over and over."""
        obs = self.seen.get(enemy)
        if obs is None:
            return None
        key, horizon = (enemy, obs.step), int(horizon)
        if (told := self.told.get(key)) is not None:
            longest, plan = told
            return None if plan is None or horizon > longest else plan[:horizon]
        with self.seats[enemy.enemy].paused():  # the enemy's time, not the asker's
            plan = self.seats[enemy].script(obs, horizon)
        self.told = {k: v for k, v in self.told.items() if k[1] == obs.step}  # this step's
        self.told[key] = (horizon, plan)
        return plan

    def start(self, arena: Arena, rngs: dict[Team, np.random.Generator]) -> None:
        """Start both strategies, the defender first (isolated ones' children asked for
        together)."""
        isolated = [(seat, seat.request(arena, rngs[team], seat.granted))
                    for team, seat in self.seats.items() if isinstance(seat, ProcessSeat)]
        if len(isolated) > 1:
            ProcessSeat.reserve(isolated)
        for team in TEAMS:
            seat = self.seats[team]
            oracle = (lambda h, e=team.enemy: self._script(e, h)) if seat.granted else None
            seat.start(arena, rngs[team], oracle)

    def play(self, match: Match, max_steps: int, times: dict[str, list[float]],
             figures: dict[str, list[dict[str, Any]]]) -> None:
        """Play the match's periods until it is over or has played ``max_steps``, each
        team's planning time and figures appended to its lists."""
        # Names bound once: the loop runs tens of thousands of times a tournament.
        turns = [(team, self.seats[team], self.seats[team.enemy], times[team.value].append,
                  figures[team.value].append) for team in TEAMS]
        seen, order = self.seen, match.order
        while match.step < max_steps and not match.over:
            seen.update(match.observe())
            for team, seat, enemy, timed, figured in turns:
                try:
                    dest, info, elapsed = seat.step(seen[team])
                except StrategyFailed:
                    enemy.check()  # a fault of the enemy's, serving this step, comes first
                    raise
                enemy.check()
                seat.check()  # its own script's, asked by the enemy's inside this step
                timed(elapsed)
                figured(info)
                order(team, dest)
            match.advance()


def play_on(
    engine: type[Match],
    arena: Arena,
    defender: Strategy | Recipe,
    attacker: Strategy | Recipe,
    seed: int,
    params: Mapping[str, Any] | None = None,
    *,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    max_steps: int | None = None,
    keep_trajectories: bool = True,
    isolation: str = "none",
    memory_limit: int | None = DEFAULT_MEMORY_LIMIT,
    match_budget: float | None = MATCH_BUDGET,
) -> MatchRecord:
    """Play one match on ``engine`` (with its ``params``) and return its record; a failing
    strategy ends it, never the caller.

    ``defender`` and ``attacker`` are strategies, or recipes (made where they play: under
    ``isolation = "process"`` in a process of their own, see ``tournament.play.seats``)."""
    begin = start_match(arena, seed, max_steps)
    match = engine.start(arena, begin, params or {}, keep_trajectories=keep_trajectories)
    times: dict[str, list[float]] = {t.value: [] for t in TEAMS}
    figures: dict[str, list[dict[str, Any]]] = {t.value: [] for t in TEAMS}
    status, end, message, at_fault = "normal", "max_steps", None, None

    players = Players(defender, attacker, time_limit=time_limit, isolation=isolation,
                      memory_limit=memory_limit, match_budget=match_budget)
    try:
        with players:
            players.start(arena, {Team.DEFENDER: begin.defender_rng,
                                  Team.ATTACKER: begin.attacker_rng})
            players.play(match, begin.max_steps, times, figures)
            end = "all_inactive" if match.over else "max_steps"
    except StrategyFailed as failure:
        status = end = failure.status
        message = clean(str(failure))
        at_fault = failure.team.value

    return MatchRecord(
        arena=arena.name, arena_digest=arena.digest, width=arena.width,
        defender=players.label(Team.DEFENDER), attacker=players.label(Team.ATTACKER),
        seed=begin.seed, rules=arena.rules.to_dict(), max_steps=begin.max_steps,
        time_limit=time_limit, status=status, end=end, message=message, at_fault=at_fault,
        planning_time=times, figures=figures, oracle=players.oracle,
        versions=dict(versions()), **match.record())
