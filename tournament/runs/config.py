"""Tournament configuration: which variants play where, how often; from TOML or arguments."""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tournament.checker import Checker, kind_of
from tournament.choices import (
    DEFAULT_ARENAS,
    DEFAULT_ATTACKERS,
    DEFAULT_DEFENDERS,
    DEFAULT_SEEDS,
    DEFAULT_TIME_LIMIT,
    MATCH_BUDGET,
)
from tournament.errors import SpecError
from tournament.files import load_toml
from tournament.game.arena import read_rules
from tournament.game.engine_options import read_engine
from tournament.limits import (
    MAX_MATCH_BUDGET,
    MAX_MATCHES,
    MAX_SEED,
    MAX_SEEDS,
    MAX_STEPS,
    MAX_TIME_LIMIT,
)
from tournament.play.seats import DEFAULT_MEMORY_LIMIT, ISOLATIONS
from tournament.variant import format_label, parse_variant

DEFAULT_ISOLATION = "auto"
PAIRINGS = ("seed", "match")
"""How match seeds are drawn (``TournamentConfig.pairing``)."""


@dataclass(frozen=True)
class TournamentConfig:
    """Everything that defines a tournament's matches (and so its identity)."""

    defenders: tuple[str, ...] = DEFAULT_DEFENDERS
    attackers: tuple[str, ...] = DEFAULT_ATTACKERS
    arenas: tuple[str, ...] = DEFAULT_ARENAS
    seeds: int = DEFAULT_SEEDS
    seed: int = 0
    """The tournament seed: every match's seed is derived from it and the match's identity."""
    time_limit: float | None = DEFAULT_TIME_LIMIT
    max_steps: int | None = None
    rules: dict[str, Any] = field(default_factory=dict)
    engine: dict[str, Any] | None = None
    """The engine for every match (``{"kind": "cornell", ...}``); None: each arena's own."""
    name: str | None = None
    description: str = ""
    isolation: str = DEFAULT_ISOLATION
    """Where strategies play: ``auto`` (built-ins in the worker, others in a process of their
    own), ``none`` or ``process`` (see ``tournament.play.seats``)."""
    memory_limit: int = DEFAULT_MEMORY_LIMIT
    match_budget: float | None = MATCH_BUDGET
    """Seconds each strategy may think over one whole match (None: no budget)."""
    pairing: str = "seed"
    """How match seeds are drawn: ``seed`` (every pairing plays seed index i from one match
    seed, so strategies are compared on the same starts, scripts and draws: common random
    numbers) or ``match`` (a seed per pairing, as runs stored before pairing was chosen)."""

    def to_dict(self) -> dict[str, Any]:
        """The configuration as a JSON-ready dict (isolation only where not the default: it
        changes no honest result, and runs stored before it keep their identity)."""
        extra: dict[str, Any] = {}
        if self.isolation != DEFAULT_ISOLATION:
            extra["isolation"] = self.isolation
        if self.memory_limit != DEFAULT_MEMORY_LIMIT:
            extra["memory_limit"] = self.memory_limit
        if self.match_budget != MATCH_BUDGET:
            extra["match_budget"] = self.match_budget
        if self.pairing != "match":  # runs stored before pairing was chosen are "match"
            extra["pairing"] = self.pairing
        return extra | {
            "defenders": list(self.defenders),
            "attackers": list(self.attackers),
            "arenas": list(self.arenas),
            "seeds": self.seeds,
            "seed": self.seed,
            "time_limit": self.time_limit,
            "max_steps": self.max_steps,
            "rules": dict(self.rules),
            "engine": self.engine,
            "description": self.description,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], name: str | None = None) -> TournamentConfig:
        """The inverse of ``to_dict`` (a stored run's configuration)."""
        return cls(
            defenders=tuple(data["defenders"]),
            attackers=tuple(data["attackers"]),
            arenas=tuple(data["arenas"]),
            seeds=int(data["seeds"]),
            seed=int(data["seed"]),
            time_limit=data["time_limit"],
            max_steps=data["max_steps"],
            rules=dict(data["rules"]),
            engine=data.get("engine"),
            name=name,
            description=data.get("description", ""),
            isolation=data.get("isolation", DEFAULT_ISOLATION),
            memory_limit=data.get("memory_limit", DEFAULT_MEMORY_LIMIT),
            match_budget=data.get("match_budget", MATCH_BUDGET),
            pairing=data.get("pairing", "match"),
        )

    @property
    def digest(self) -> str:
        """A short hash of what defines the matches."""
        data = {k: v for k, v in self.to_dict().items() if k != "description"}
        if data["engine"] is None:
            del data["engine"]  # runs stored before engines were configurable keep their name
        text = json.dumps(data, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:10]

    @property
    def run_name(self) -> str:
        """The run's name: given, or ``default`` for the default tournament, else by digest."""
        if self.name:
            return self.name
        return "default" if self == TournamentConfig() else f"run-{self.digest}"

    def check_size(self, where: str = "the tournament") -> None:
        """Refuse a tournament of more matches than one run may hold."""
        if self.total > MAX_MATCHES:
            raise SpecError(f"{where}: {self.total} matches ({len(self.arenas)} arenas x "
                            f"{len(self.defenders)} defenders x {len(self.attackers)} attackers "
                            f"x {self.seeds} seeds); a run may have at most {MAX_MATCHES}")

    @property
    def total(self) -> int:
        """Number of matches."""
        return len(self.defenders) * len(self.attackers) * len(self.arenas) * self.seeds


MAX_RUN_NAME = 100
"""Characters in a run's name (it names the report's folder too)."""


def run_name_fault(name: str) -> str | None:
    """What keeps ``name`` from naming a run (it becomes a folder name of reports), or None."""
    if not name.strip():
        return "must not be empty"
    if len(name) > MAX_RUN_NAME:
        return f"has {len(name)} characters, more than {MAX_RUN_NAME}"
    if any(not ch.isprintable() for ch in name):
        return "must not hold control characters (a newline, a tab)"
    if "/" in name or "\\" in name or name in (".", ".."):
        return "must not be a path: no / or \\, not . or .."
    if name.startswith("-"):
        return "must not start with - (it would read as an option)"
    return None


def load_config(path: str | Path) -> TournamentConfig:
    """Read a tournament TOML file; every fault names the file, the key and what is wrong."""
    path = Path(path)
    data = load_toml(path, "tournament")
    return config_from_dict(data, source=str(path), default_name=path.stem)


def _arenas(check: Checker, value: Any, key: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(
            isinstance(a, str) and a for a in value):
        raise check.fail(key, "must be a non-empty list of arena names or paths")
    base = Path(check.source).parent  # an arena file is named from the tournament file's folder
    return tuple(str(base / a) if a.endswith(".toml") and not Path(a).is_absolute() else a
                 for a in value)


def _variants(check: Checker, value: Any, key: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise check.fail(key, "must be a non-empty list of strategy specs or tables")
    labels = []
    for i, item in enumerate(value):
        where = f"{key}[{i}]"
        if isinstance(item, str):
            labels.append(check.within(where, functools.partial(parse_variant, item)).label)
        elif isinstance(item, dict):
            check.check_keys(item, ("strategy", "params", "oracle"), where)
            if not isinstance(item.get("strategy"), str):
                raise check.fail(f"{where}.strategy", "is missing (a strategy name)")
            params = check.table(item.get("params", {}), f"{where}.params")
            if "oracle" in params:
                raise check.fail(f"{where}.params.oracle", "the oracle is granted beside "
                                                           "params: oracle = true")
            oracle = check.boolean(item.get("oracle", False), f"{where}.oracle")
            labels.append(format_label(item["strategy"],
                                       {**params, **({"oracle": True} if oracle else {})}))
        else:
            raise check.fail(where, f"must be a strategy spec or a table, not {kind_of(item)}")
    if len(set(labels)) != len(labels):
        dup = next(x for x in labels if labels.count(x) > 1)
        raise check.fail(key, f"variant {dup!r} is listed twice")
    return tuple(labels)


def _engine(check: Checker, value: Any, key: str) -> dict[str, Any]:
    kind, params = read_engine(check, value, key)
    return {"kind": kind, **params}


_READERS: dict[str, Callable[[Checker, Any, str], Any]] = {
    "defenders": _variants,
    "attackers": _variants,
    "arenas": _arenas,
    "seeds": lambda c, v, k: c.integer(v, k, minimum=1, maximum=MAX_SEEDS),
    "seed": lambda c, v, k: c.integer(v, k, minimum=0, maximum=MAX_SEED),
    "max_steps": lambda c, v, k: c.integer(v, k, minimum=1, maximum=MAX_STEPS),
    "time_limit": lambda c, v, k: c.seconds(v, k, maximum=MAX_TIME_LIMIT),
    "match_budget": lambda c, v, k: c.seconds(v, k, maximum=MAX_MATCH_BUDGET),
    "rules": read_rules,
    "engine": _engine,
    "isolation": lambda c, v, k: c.choice(v, k, ISOLATIONS),
    "pairing": lambda c, v, k: c.choice(v, k, PAIRINGS),
    "memory_limit": lambda c, v, k: c.integer(v, k, minimum=64, maximum=1 << 20, unit="MiB"),
    "name": lambda c, v, k: c.string(v, k, blank=False).strip(),
    "description": lambda c, v, k: c.string(v, k),
}
"""Each key of a tournament file, and how its value is read (checked, in this order)."""


def config_from_dict(data: dict[str, Any], *, source: str, default_name: str) -> TournamentConfig:
    """Validate a parsed tournament file."""
    check = Checker(source)
    if isinstance(data.get("league"), dict):
        raise check.fail("league", "is a league's table: play this file with `tournament "
                                   "league FILE` (`tournament run` plays a round robin)")
    check.check_keys(data, _READERS)
    out = {key: read(check, data[key], key) for key, read in _READERS.items() if key in data}
    name = out.setdefault("name", default_name)
    if fault := run_name_fault(name):
        raise check.fail("name", fault if "name" in data else
                         f"the file's name {name!r} cannot name a run ({fault}); give "
                         f"name = \"...\"")
    config = TournamentConfig(**out)
    config.check_size(source)
    return config
