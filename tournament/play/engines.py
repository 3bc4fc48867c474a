"""Which engine plays a match: the simple one (default) or the Cornell-like one."""

from __future__ import annotations

from typing import Any

from tournament.choices import DEFAULT_TIME_LIMIT, MATCH_BUDGET
from tournament.game.arena import Arena
from tournament.game.engine_options import engine_from_spec
from tournament.game.record import MatchRecord
from tournament.game.team import Team
from tournament.play.cornell import CornellMatch
from tournament.play.loop import Match, play_on
from tournament.play.seats import DEFAULT_MEMORY_LIMIT, Recipe
from tournament.play.simple import SimpleMatch
from tournament.play.strategy import Strategy
from tournament.plugins.manager import shared_arena_registry, shared_strategy_registry

ENGINES: dict[str, type[Match]] = {cls.kind: cls for cls in (SimpleMatch, CornellMatch)}
"""Each engine's match class, by the kind a spec names (its options: ``ENGINE_OPTIONS`` of
``tournament.game.engine_options``)."""


def play(
    arena: Arena,
    defender: Strategy | Recipe,
    attacker: Strategy | Recipe,
    seed: int,
    engine: str | dict[str, Any] | None = None,
    *,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    max_steps: int | None = None,
    isolation: str = "none",
    memory_limit: int | None = DEFAULT_MEMORY_LIMIT,
    match_budget: float | None = MATCH_BUDGET,
) -> MatchRecord:
    """Play one match on ``engine`` (a spec like ``cornell:latency=1``, a table with
    ``kind``, or None for the arena's own engine, which is the simple one unless its file
    says otherwise)."""
    kind, params = engine_from_spec(engine if engine is not None else (arena.engine or None))
    return play_on(ENGINES[kind], arena, defender, attacker, seed, params,
                   time_limit=time_limit, max_steps=max_steps, isolation=isolation,
                   memory_limit=memory_limit, match_budget=match_budget)


def play_match(
    arena: Arena | str,
    defender: Strategy | Recipe | str,
    attacker: Strategy | Recipe | str,
    seed: int = 0,
    *,
    engine: str | dict[str, Any] | None = None,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    max_steps: int | None = None,
    isolation: str = "none",
    memory_limit: int | None = DEFAULT_MEMORY_LIMIT,
    match_budget: float | None = MATCH_BUDGET,
) -> MatchRecord:
    """Play one match and return its record (``tournament.play_match``, the public entry).

    ``arena`` is an Arena, a registered name or a path to an arena file; ``defender`` and
    ``attacker`` are strategies or specs (``"lp-defense:horizon=4"``), looked up in the
    registries. ``engine`` is as in ``play`` (None: the arena's own). ``isolation`` is
    ``"none"`` (every strategy in this process), ``"process"`` or ``"auto"`` (plugin
    strategies in a process of their own, as a tournament plays them). A failing strategy
    ends the match (its ``status`` and ``at_fault`` say so), never the caller."""
    if isinstance(arena, str):
        arena = shared_arena_registry().resolve(arena)
    seats: dict[Team, Strategy | Recipe] = {}
    for team, player in ((Team.DEFENDER, defender), (Team.ATTACKER, attacker)):
        seats[team] = (shared_strategy_registry().recipe(player, team)
                       if isinstance(player, str) else player)
    return play(arena, seats[Team.DEFENDER], seats[Team.ATTACKER], seed, engine,
                time_limit=time_limit, max_steps=max_steps, isolation=isolation,
                memory_limit=memory_limit, match_budget=match_budget)
