"""Populations of a league: read from a TOML file (a tournament file whose strategy entries
may be grids of parameter values, and a ``[league]`` table), or generated as variants of
the cheap built-in strategies' parameters."""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path
from typing import Any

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


_LEAGUE_KEYS = {"budget", "batch", "target", "top", "confidence", "draws", "weight_tolerance",
                "resolution"}


def load_league(path: str | Path) -> tuple[TournamentConfig, dict[str, Any]]:
    """A league file: a tournament file (``tournament.runs.config``) whose ``defenders`` and
    ``attackers`` entries may also be grids (``{strategy = "drone", grid = {speed = [0.5,
    1.0]}}``), and a ``[league]`` table of options (budget, batch, target, top, confidence,
    draws, weight_tolerance, resolution); the configuration and the options it sets."""
    path = Path(path)
    data = dict(load_toml(path, "league"))
    source = str(path)
    options = data.pop("league", {})
    if not isinstance(options, dict):
        raise SpecError(f"{source}: league: must be a table of options")
    for key in options:
        if key not in _LEAGUE_KEYS:
            raise SpecError(f"{source}: league.{key}: unknown key (expected one of: "
                            f"{', '.join(sorted(_LEAGUE_KEYS))})")
    for team in ("defenders", "attackers"):
        if isinstance(data.get(team), list):
            data[team] = _expand(data[team], f"{source}: {team}")
    seeds = data.get("seeds", 1)
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= MAX_SEEDS:
        raise SpecError(f"{source}: seeds: must be an integer from 1 to {MAX_SEEDS}, not "
                        f"{seeds!r}")
    # A league plays only some of its matches: it may have more than a run plays in full,
    # so the file is checked as one seed's tournament.
    config = config_from_dict({**data, "seeds": 1}, source=source, default_name=path.stem)
    config = dataclasses.replace(config, seeds=seeds)
    return config, league_options(options, source)


def _expand(entries: list[Any], where: str) -> list[Any]:
    out: list[Any] = []
    for i, item in enumerate(entries):
        if isinstance(item, dict) and "grid" in item:
            grid, strategy = item["grid"], item.get("strategy")
            if not isinstance(strategy, str):
                raise SpecError(f"{where}[{i}].strategy: is missing (a strategy name)")
            if set(item) - {"strategy", "grid", "params"}:
                extra = sorted(set(item) - {"strategy", "grid", "params"})[0]
                raise SpecError(f"{where}[{i}].{extra}: unknown key in a grid (expected: "
                                "strategy, grid, params)")
            if not isinstance(grid, dict) or not grid or not all(
                    isinstance(v, list) and v for v in grid.values()):
                raise SpecError(f"{where}[{i}].grid: must be a table of non-empty lists of "
                                "values")
            params = item.get("params", {})
            if not isinstance(params, dict):
                raise SpecError(f"{where}[{i}].params: must be a table of parameter values")
            out.extend(grid_labels(strategy, grid, params))
        else:
            out.append(item)
    return out


def league_options(values: dict[str, Any], source: str) -> dict[str, Any]:
    """A ``[league]`` table checked into ``LeagueOptions`` keywords."""
    out: dict[str, Any] = {}
    for key in ("budget", "batch", "top", "draws"):
        if key in values:
            value = values[key]
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise SpecError(f"{source}: league.{key}: must be a positive integer, not "
                                f"{value!r}")
            out[key] = value
    if "confidence" in values:
        value = values["confidence"]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                0.5 < value < 1):
            raise SpecError(f"{source}: league.confidence: must be above 0.5 and below 1, not "
                            f"{value!r}")
        out["confidence"] = float(value)
    if "resolution" in values:
        value = values["resolution"]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                0 <= value < 1):
            raise SpecError(f"{source}: league.resolution: must be from 0 to below 1, not "
                            f"{value!r}")
        out["resolution"] = float(value)
    if "weight_tolerance" in values:
        value = values["weight_tolerance"]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                0 <= value < 1):
            raise SpecError(f"{source}: league.weight_tolerance: must be from 0 to below 1, "
                            f"not {value!r}")
        out["weight_tolerance"] = float(value)
    if "target" in values:
        value = values["target"]
        targets = [value] if isinstance(value, str) else value
        if not isinstance(targets, list) or not targets or any(t not in TARGETS
                                                               for t in targets):
            raise SpecError(f"{source}: league.target: must be one or more of "
                            f"{', '.join(TARGETS)}, not {value!r}")
        out["targets"] = tuple(targets)
    LeagueOptions(**out).check()
    return out
