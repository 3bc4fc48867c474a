"""Populations of a league: read from a TOML file (a tournament file whose strategy entries
may be grids of parameter values, and a ``[league]`` table), or generated as variants of
the cheap built-in strategies' parameters."""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tournament.checker import Checker, kind_of
from tournament.errors import SpecError
from tournament.files import load_toml
from tournament.limits import MAX_SEEDS
from tournament.runs.config import TournamentConfig, config_from_dict
from tournament.runs.league import TARGETS, LeagueOptions
from tournament.variant import format_label

_FLOAT_STEPS = [round(0.05 * i, 2) for i in range(21)]

BUILTIN_DEFENDER_GRIDS: tuple[tuple[str, dict[str, list[Any]]], ...] = (
    ("greedy", {}),
    ("assign", {"target": ["intercept", "position"], "model": ["shortest", "line"],
                "cover": [0, 1, 2]}),
    ("pursuit", {"wander": _FLOAT_STEPS}),
    ("assign", {"target": ["intercept", "position"], "model": ["adaptive"],
                "memory": [1, 3, 6], "cover": [0, 1, 2]}),
    ("stay", {}),
)
"""Defender variants of the baselines (cheap on small arenas: no LP), in families."""

BUILTIN_ATTACKER_GRIDS: tuple[tuple[str, dict[str, list[Any]]], ...] = (
    ("drone", {"speed": [round(0.1 * i, 1) for i in range(2, 16)]}),
    ("scripted", {"source": ["generated"], "wander": [round(0.1 * i, 1) for i in range(11)]}),
    ("random-walk", {"n_dsn": list(range(8))}),
    ("drone", {"speed": [round(0.05 + 0.1 * i, 2) for i in range(2, 15)]}),
    ("stay", {}),
)
"""Attacker variants of the scripted baselines, in families."""


def grid_labels(strategy: str, grid: dict[str, list[Any]],
                params: dict[str, Any] | None = None) -> list[str]:
    """Every variant of ``strategy`` over the product of ``grid``'s values (with the fixed
    ``params``), as labels."""
    keys = sorted(grid)
    return [format_label(strategy, {**(params or {}), **dict(zip(keys, values, strict=True))})
            for values in itertools.product(*(grid[k] for k in keys))]


def _interleaved(families: tuple[tuple[str, dict[str, list[Any]]], ...]) -> list[str]:
    """The families' variants taken one from each family in turn (so a prefix of any length
    mixes them)."""
    lists = [grid_labels(name, grid) for name, grid in families]
    out: list[str] = []
    for group in itertools.zip_longest(*lists):
        out.extend(label for label in group if label is not None and label not in out)
    return out


def builtin_population(defenders: int, attackers: int) -> tuple[list[str], list[str]]:
    """``defenders`` defender and ``attackers`` attacker variants of the cheap built-ins'
    parameters (plugin-free; LP-free, so a match on ``small`` takes milliseconds)."""
    pools = _interleaved(BUILTIN_DEFENDER_GRIDS), _interleaved(BUILTIN_ATTACKER_GRIDS)
    for team, wanted, pool in (("defender", defenders, pools[0]),
                               ("attacker", attackers, pools[1])):
        if not 1 <= wanted <= len(pool):
            raise SpecError(f"--generate: {wanted} {team}s asked for; the built-ins' variants "
                            f"make from 1 to {len(pool)}")
    return pools[0][:defenders], pools[1][:attackers]


def _targets(check: Checker, value: Any, key: str) -> tuple[str, ...]:
    targets = [value] if isinstance(value, str) else value
    if not isinstance(targets, list):
        raise check.fail(key, f"must be one or a list of {', '.join(TARGETS)}, not "
                              f"{kind_of(value)}")
    if not targets:
        raise check.fail(key, "must not be empty")
    return tuple(check.choice(t, f"{key}[{i}]" if targets is value else key, TARGETS)
                 for i, t in enumerate(targets))


_LEAGUE_READERS: dict[str, tuple[str, Callable[[Checker, Any, str], Any]]] = {
    "budget": ("budget", lambda c, v, k: c.integer(v, k, minimum=1)),
    "batch": ("batch", lambda c, v, k: c.integer(v, k, minimum=1)),
    "target": ("targets", _targets),
    "top": ("top", lambda c, v, k: c.integer(v, k, minimum=1)),
    "confidence": ("confidence", lambda c, v, k: c.number(v, k, above=0.5, below=1)),
    "draws": ("draws", lambda c, v, k: c.integer(v, k, minimum=1)),
    "weight_tolerance": ("weight_tolerance",
                         lambda c, v, k: c.number(v, k, minimum=0, below=1)),
    "resolution": ("resolution", lambda c, v, k: c.number(v, k, minimum=0, below=1)),
}
"""Each key of a league file's ``[league]`` table: the ``LeagueOptions`` field it sets, and
how its value is read."""


def load_league(path: str | Path) -> tuple[TournamentConfig, dict[str, Any]]:
    """A league file: a tournament file (``tournament.runs.config``) whose ``defenders`` and
    ``attackers`` entries may also be grids (``{strategy = "drone", grid = {speed = [0.5,
    1.0]}}``), and a ``[league]`` table of options (budget, batch, target, top, confidence,
    draws, weight_tolerance, resolution); the configuration and the options it sets."""
    path = Path(path)
    data = dict(load_toml(path, "league"))
    check = Checker(str(path))
    options = check.table(data.pop("league", {}), "league")
    for team in ("defenders", "attackers"):
        if isinstance(data.get(team), list):
            data[team] = _expand(check, data[team], team)
    seeds = check.integer(data.get("seeds", 1), "seeds", minimum=1, maximum=MAX_SEEDS)
    # A league plays only some of its matches: it may have more than a run plays in full,
    # so the file is checked as one seed's tournament.
    config = config_from_dict({**data, "seeds": 1}, source=check.source, default_name=path.stem)
    config = dataclasses.replace(config, seeds=seeds)
    return config, league_options(options, check.source)


def _expand(check: Checker, entries: list[Any], key: str) -> list[Any]:
    out: list[Any] = []
    for i, item in enumerate(entries):
        if isinstance(item, dict) and "grid" in item:
            where = f"{key}[{i}]"
            check.check_keys(item, ("strategy", "grid", "params"), where)
            strategy = item.get("strategy")
            if not isinstance(strategy, str):
                raise check.fail(f"{where}.strategy", "is missing (a strategy name)")
            grid = check.table(item["grid"], f"{where}.grid")
            if not grid:
                raise check.fail(f"{where}.grid", "must not be empty")
            for name, values in grid.items():
                if not isinstance(values, list):
                    raise check.fail(f"{where}.grid.{name}",
                                     f"must be a list of values, not {kind_of(values)}")
                if not values:
                    raise check.fail(f"{where}.grid.{name}", "must not be empty")
            params = check.table(item.get("params", {}), f"{where}.params")
            out.extend(grid_labels(strategy, grid, params))
        else:
            out.append(item)
    return out


def league_options(values: dict[str, Any], source: str) -> dict[str, Any]:
    """A ``[league]`` table checked into ``LeagueOptions`` keywords."""
    check = Checker(source)
    check.check_keys(values, _LEAGUE_READERS, "league")
    out = {name: read(check, values[key], f"league.{key}")
           for key, (name, read) in _LEAGUE_READERS.items() if key in values}
    check.within("league", LeagueOptions(**out).check)
    return out
