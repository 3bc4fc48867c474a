"""One planning step from a given state, outside a match (``tournament plan``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tournament.errors import SpecError
from tournament.files import load_json
from tournament.game.arena import Arena
from tournament.game.rules import IllegalMove, validate_orders
from tournament.game.team import Team
from tournament.play.seats import DEFAULT_MEMORY_LIMIT, Clock, Recipe, StrategyFailed, make_seat
from tournament.play.simple import DEFAULT_TIME_LIMIT
from tournament.play.strategy import Strategy, observe

STATE_KEYS = ("defenders", "attackers", "defenders_prev", "attackers_prev")


def load_state(path: str | Path, arena: Arena) -> dict[str, np.ndarray]:
    """Read STATE.json: sector ids of both teams now (and optionally one step earlier)."""
    path = Path(path)
    return state_from_data(load_json(path, "state"), arena, str(path))


def state_from_data(data: Any, arena: Arena, path: str) -> dict[str, np.ndarray]:
    """Validate a parsed state file (``path`` names it in every fault)."""
    if not isinstance(data, dict):
        raise SpecError(f"{path}: must hold a JSON object with {', '.join(STATE_KEYS[:2])}")
    unknown = sorted(set(data) - set(STATE_KEYS))
    if unknown:
        raise SpecError(f"{path}: {unknown[0]}: unknown key (expected one of: "
                        f"{', '.join(STATE_KEYS)})")
    state: dict[str, np.ndarray] = {}
    for key in STATE_KEYS:
        if key not in data:
            if key.endswith("_prev"):
                continue
            raise SpecError(f"{path}: {key}: is missing")
        value = data[key]
        if not isinstance(value, list):
            raise SpecError(f"{path}: {key}: must be a list of sectors (ids or [row, col])")
        value = [_sector(v, arena, f"{path}: {key}[{i}]") for i, v in enumerate(value)]
        for i, s in enumerate(value):
            if not 0 <= s < arena.n_sectors:
                raise SpecError(f"{path}: {key}[{i}]: sector {s} is off the grid of "
                                f"{arena.name!r} (ids 0-{arena.n_sectors - 1})")
            if arena.obstacle_mask[s]:
                raise SpecError(f"{path}: {key}[{i}]: sector {s} is an obstacle")
        if len(set(value)) != len(value):
            raise SpecError(f"{path}: {key}: two units in one sector")
        state[key] = np.array(value, dtype=np.int64)
    if not len(state["defenders"]):
        raise SpecError(f"{path}: defenders: needs at least one defender")
    for key, setup in (("defenders", arena.defenders), ("attackers", arena.attackers)):
        if len(state[key]) > setup.count:
            raise SpecError(f"{path}: {key}: {len(state[key])} units, but arena "
                            f"{arena.name!r} has {setup.count} {key}")
    inside = arena.dz_mask[state["defenders"]]
    if inside.any():
        s = int(state["defenders"][np.argmax(inside)])
        raise SpecError(f"{path}: defenders: sector {s} is in the defense zone")
    if np.intersect1d(state["defenders"], state["attackers"]).size:
        raise SpecError(f"{path}: a defender and an attacker share a sector")
    for team in ("defenders", "attackers"):
        prev = state.get(f"{team}_prev")
        if prev is None:
            continue
        if len(prev) != len(state[team]):
            raise SpecError(f"{path}: {team}_prev: {len(prev)} sectors for "
                            f"{len(state[team])} {team}")
        if not arena.is_step(prev, state[team]).all():
            raise SpecError(f"{path}: {team}_prev: not one move from {team}")
    return state


def _sector(value: Any, arena: Arena, where: str) -> int:
    """A sector given as an id or as [row, col] (as in arena files)."""
    def whole(v: Any) -> bool:
        return isinstance(v, int) and not isinstance(v, bool)

    if whole(value):
        return value
    if isinstance(value, list) and len(value) == 2 and all(whole(v) for v in value):
        row, col = value
        if not (0 <= row < arena.height and 0 <= col < arena.width):
            raise SpecError(f"{where}: [{row}, {col}] is off the {arena.width} x "
                            f"{arena.height} grid of {arena.name!r}")
        return row * arena.width + col
    raise SpecError(f"{where}: must be a sector id or [row, col], not {value!r}")


def plan_step(arena: Arena, strategy: Strategy | Recipe, team: Team,
              state: dict[str, np.ndarray], seed: int = 0, *, isolation: str = "none",
              time_limit: float | None = DEFAULT_TIME_LIMIT,
              memory_limit: int | None = DEFAULT_MEMORY_LIMIT) -> dict[str, Any]:
    """Run the strategy's ``step`` once on the state, held to the engine's rules: the same
    seat (isolation), time limit and validation of its answer. Its moves and step figures;
    a fault raises ``StrategyFailed``."""
    own_key, enemy_key = ("defenders", "attackers") if team is Team.DEFENDER else (
        "attackers", "defenders")
    own, enemy = state[own_key], state[enemy_key]
    own_active = np.ones(len(own), dtype=bool)
    enemy_active = np.ones(len(enemy), dtype=bool)
    if team is Team.ATTACKER:
        own_active = ~arena.dz_mask[own]
    else:
        enemy_active = ~arena.dz_mask[enemy]
    obs = observe(0, own, own_active, enemy, enemy_active,
                  state.get(f"{enemy_key}_prev", enemy), state.get(f"{own_key}_prev", own))
    recipe = strategy if isinstance(strategy, Recipe) else Recipe.of(strategy)
    clock = Clock(time_limit)
    seat = make_seat(recipe, team, isolation, clock, memory_limit)
    with clock:
        try:
            seat.start(arena, np.random.default_rng(seed), None)
            dest, figures, elapsed = seat.step(obs)
            try:
                moves = validate_orders(arena, team, own, own_active, dest)
            except IllegalMove as exc:
                raise StrategyFailed(team, "illegal_move", f"{team.value}: {exc}") from None
        finally:
            seat.close()
    out: dict[str, Any] = {"moves": moves, "planning_s": elapsed}
    for key in ("objective", "build_s", "solve_s", "variables", "constraints", "integral",
                "status"):
        out[key] = figures.get(key)
    out["figures"] = {k: v for k, v in figures.items() if k not in out}
    return out
