"""Which engine plays a match: the simple one (default) or the Cornell-like one."""

from __future__ import annotations

from typing import Any

from tournament.arena import Arena
from tournament.cornell import CornellOptions, engine_from_spec, play_cornell
from tournament.engine import DEFAULT_TIME_LIMIT, play_match
from tournament.record import MatchRecord
from tournament.seats import DEFAULT_MEMORY_LIMIT, Recipe
from tournament.strategy import Strategy

ENGINES = ("simple", "cornell")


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
) -> MatchRecord:
    """Play one match on ``engine`` (a spec like ``cornell:latency=1``, a table with
    ``kind``, or None for the arena's own engine, which is the simple one unless its file
    says otherwise)."""
    kind, params = engine_from_spec(engine if engine is not None else (arena.engine or None))
    if kind == "cornell":
        return play_cornell(arena, defender, attacker, seed, CornellOptions(**params),
                            time_limit=time_limit, max_steps=max_steps, isolation=isolation,
                            memory_limit=memory_limit)
    return play_match(arena, defender, attacker, seed, time_limit=time_limit,
                      max_steps=max_steps, isolation=isolation, memory_limit=memory_limit)
