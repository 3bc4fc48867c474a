"""The simple engine: plays one match on the sector grid, step by step (SPEC section 1)."""

from __future__ import annotations

import functools
import hashlib
import platform
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

import tournament
from tournament.choices import DEFAULT_TIME_LIMIT, MATCH_BUDGET
from tournament.game.arena import Arena
from tournament.game.record import MatchRecord
from tournament.game.rules import GameState, IllegalMove
from tournament.game.team import Team
from tournament.play.seats import (
    DEFAULT_MEMORY_LIMIT,
    Clock,
    ProcessSeat,
    Recipe,
    StrategyFailed,
    make_seat,
)
from tournament.play.strategy import Observation, Strategy, observe
from tournament.text import clean


@functools.cache
def versions() -> dict[str, str]:
    """Versions of the software that produced a record."""
    from importlib.metadata import PackageNotFoundError, version

    import scipy

    out = {
        "tournament": tournament.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }
    # OR-Tools solves every LP figure; the others shape what the tool does and shows.
    for dist in ("ortools", "pluggy", "rich", "matplotlib"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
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
    starts, _, _, net_rng = (np.random.default_rng(c)
                             for c in np.random.SeedSequence(int(seed)).spawn(4))
    d_rng, a_rng = (np.random.default_rng(strategy_seed(seed, t))
                    for t in (Team.DEFENDER, Team.ATTACKER))
    return MatchStart(int(seed), arena.max_steps if max_steps is None else max_steps, d_rng,
                      a_rng, net_rng, arena.defenders.sample(starts),
                      arena.attackers.sample(starts))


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
        obs = self.seen.get(enemy)
        return None if obs is None else self.seats[enemy].script(obs, int(horizon))

    def start(self, arena: Arena, rngs: dict[Team, np.random.Generator]) -> None:
        """Start both strategies, the defender first (isolated ones' children asked for
        together)."""
        isolated = [(seat, seat.request(arena, rngs[team], seat.granted))
                    for team, seat in self.seats.items() if isinstance(seat, ProcessSeat)]
        if len(isolated) > 1:
            ProcessSeat.reserve(isolated)
        for team in (Team.DEFENDER, Team.ATTACKER):
            seat = self.seats[team]
            oracle = (lambda h, e=team.enemy: self._script(e, h)) if seat.granted else None
            seat.start(arena, rngs[team], oracle)

    def step(self, team: Team, obs: Observation) -> tuple[np.ndarray, dict[str, Any], float]:
        """The team's answer to ``obs``: destinations, figures and its planning time."""
        answer = self.seats[team].step(obs)
        self.seats[team.enemy].check()
        return answer


def play_match(
    arena: Arena,
    defender: Strategy,
    attacker: Strategy,
    seed: int,
    *,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    max_steps: int | None = None,
    on_step: Callable[[GameState], None] | None = None,
    isolation: str = "none",
    memory_limit: int | None = DEFAULT_MEMORY_LIMIT,
    match_budget: float | None = MATCH_BUDGET,
) -> MatchRecord:
    """Play one match and return its record; a failing strategy ends it, never the caller.

    ``defender`` and ``attacker`` are strategies, or recipes (made where they play: under
    ``isolation = "process"`` in a process of their own, see ``tournament.play.seats``)."""
    begin = start_match(arena, seed, max_steps)
    seed, max_steps = begin.seed, begin.max_steps
    d_rng, a_rng = begin.defender_rng, begin.attacker_rng
    d_start, a_start = begin.defenders, begin.attackers
    state = GameState(arena, d_start, a_start)
    times: dict[str, list[float]] = {Team.DEFENDER.value: [], Team.ATTACKER.value: []}
    figures: dict[str, list[dict[str, Any]]] = {Team.DEFENDER.value: [], Team.ATTACKER.value: []}
    d_path, a_path = [d_start.tolist()], [a_start.tolist()]
    status, end, message, at_fault = "normal", "max_steps", None, None

    players = Players(defender, attacker, time_limit=time_limit, isolation=isolation,
                      memory_limit=memory_limit, match_budget=match_budget)
    try:
        with players:
            players.start(arena, {Team.DEFENDER: d_rng, Team.ATTACKER: a_rng})
            d_prev, a_prev = state.defenders, state.attackers
            d_on = np.ones(len(state.defenders), dtype=bool)
            while state.step < max_steps:
                if state.over:
                    end = "all_inactive"
                    break
                d_pos, a_pos, a_on = state.defenders, state.attackers, state.active
                seen = players.seen
                seen[Team.DEFENDER] = observe(state.step, d_pos, d_on, a_pos, a_on, a_prev,
                                              d_prev)
                seen[Team.ATTACKER] = observe(state.step, a_pos, a_on, d_pos, d_on, d_prev,
                                              a_prev)
                orders = {}
                for team in (Team.DEFENDER, Team.ATTACKER):
                    dest, info, elapsed = players.step(team, seen[team])
                    times[team.value].append(elapsed)
                    figures[team.value].append(info)
                    orders[team] = dest
                d_prev, a_prev = state.defenders, state.attackers
                try:
                    state.advance(orders[Team.DEFENDER], orders[Team.ATTACKER])
                except IllegalMove as exc:
                    raise StrategyFailed(
                        exc.team, "illegal_move", f"{exc.team.value}: {exc}"
                    ) from None
                d_path.append(state.defenders.tolist())
                a_path.append(state.attackers.tolist())
                if on_step is not None:
                    on_step(state)
            else:
                end = "all_inactive" if state.over else "max_steps"
    except StrategyFailed as failure:
        status = end = failure.status
        message = clean(str(failure))
        at_fault = failure.team.value

    return MatchRecord(
        arena=arena.name,
        arena_digest=arena.digest,
        width=arena.width,
        defender=players.label(Team.DEFENDER),
        attacker=players.label(Team.ATTACKER),
        seed=seed,
        rules=arena.rules.to_dict(),
        max_steps=max_steps,
        time_limit=time_limit,
        status=status,
        end=end,
        message=message,
        at_fault=at_fault,
        steps=state.step,
        defender_positions=d_path,
        attacker_positions=a_path,
        events=list(state.events),
        planning_time=times,
        figures=figures,
        oracle=players.oracle,
        versions=dict(versions()),
    )
