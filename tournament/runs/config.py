"""Tournament configuration: which variants play where, how often; from TOML or arguments."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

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
from tournament.game.arena import rule_problem
from tournament.game.engine_options import engine_from_spec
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

_KEYS = {"name", "seed", "seeds", "arenas", "defenders", "attackers", "time_limit",
         "max_steps", "rules", "description", "engine", "isolation", "memory_limit", "pairing",
         "match_budget"}
DEFAULT_ISOLATION = "auto"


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


def config_from_dict(data: dict[str, Any], *, source: str, default_name: str) -> TournamentConfig:
    """Validate a parsed tournament file."""

    def fail(key: str, fault: str) -> SpecError:
        return SpecError(f"{source}: {key}: {fault}")

    for key in data:
        if key not in _KEYS:
            raise fail(key, f"unknown key (expected one of: {', '.join(sorted(_KEYS))})")
    out: dict[str, Any] = {}
    for team in ("defenders", "attackers"):
        if team in data:
            out[team] = tuple(_variants(data[team], team, fail))
    if "arenas" in data:
        arenas = data["arenas"]
        if not isinstance(arenas, list) or not arenas or not all(
            isinstance(a, str) and a for a in arenas
        ):
            raise fail("arenas", "must be a non-empty list of arena names or paths")
        base = Path(source).parent
        out["arenas"] = tuple(
            str(base / a) if a.endswith(".toml") and not Path(a).is_absolute() else a
            for a in arenas
        )
    for key, minimum, maximum in (("seeds", 1, MAX_SEEDS), ("seed", 0, MAX_SEED),
                                  ("max_steps", 1, MAX_STEPS)):
        if key in data:
            value = data[key]
            if isinstance(value, bool) or not isinstance(value, int):
                raise fail(key, f"must be an integer, not {value!r}")
            if not minimum <= value <= maximum:
                raise fail(key, f"must be from {minimum} to {maximum}, not {value}")
            out[key] = value
    if "time_limit" in data:
        value = data["time_limit"]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                0 < value <= MAX_TIME_LIMIT):
            raise fail("time_limit", f"must be a number of seconds above 0 and at most "
                                     f"{MAX_TIME_LIMIT:g}, not {value!r}")
        out["time_limit"] = float(value)
    if "match_budget" in data:
        value = data["match_budget"]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                0 < value <= MAX_MATCH_BUDGET):
            raise fail("match_budget", f"must be a number of seconds above 0 and at most "
                                       f"{MAX_MATCH_BUDGET:g}, not {value!r}")
        out["match_budget"] = float(value)
    if "rules" in data:
        rules = data["rules"]
        if not isinstance(rules, dict):
            raise fail("rules", "must be a table")
        for key, value in rules.items():
            problem = rule_problem(key, value)
            if problem:
                raise fail(f"rules.{key}", problem)
        out["rules"] = dict(rules)
    if "engine" in data:
        try:
            kind, params = engine_from_spec(data["engine"])
        except SpecError as exc:
            raise fail("engine", str(exc)) from None
        out["engine"] = {"kind": kind, **params}
    if "isolation" in data:
        if data["isolation"] not in ISOLATIONS:
            raise fail("isolation", f"must be one of {', '.join(ISOLATIONS)}, not "
                                    f"{data['isolation']!r}")
        out["isolation"] = data["isolation"]
    if "pairing" in data:
        if data["pairing"] not in ("seed", "match"):
            raise fail("pairing", f"must be seed or match, not {data['pairing']!r}")
        out["pairing"] = data["pairing"]
    if "memory_limit" in data:
        value = data["memory_limit"]
        if isinstance(value, bool) or not isinstance(value, int) or not 64 <= value <= 1 << 20:
            raise fail("memory_limit", f"must be a whole number of MiB from 64 to {1 << 20}, "
                                       f"not {value!r}")
        out["memory_limit"] = value
    for key in ("name", "description"):
        if key in data:
            if not isinstance(data[key], str) or (key == "name" and not data[key].strip()):
                raise fail(key, "must be a non-empty string")
            out[key] = data[key].strip() if key == "name" else data[key]
    name = out.setdefault("name", default_name)
    if fault := run_name_fault(name):
        raise fail("name", fault if "name" in data else f"the file's name {name!r} cannot name "
                                                         f"a run ({fault}); give name = \"...\"")
    config = TournamentConfig(**out)
    config.check_size(source)
    return config


def _variants(value: Any, key: str, fail) -> list[str]:
    if not isinstance(value, list) or not value:
        raise fail(key, "must be a non-empty list of strategy specs or tables")
    labels = []
    for i, item in enumerate(value):
        where = f"{key}[{i}]"
        if isinstance(item, str):
            try:
                variant = parse_variant(item)
            except SpecError as exc:
                raise fail(where, str(exc)) from None
            labels.append(variant.label)
        elif isinstance(item, dict):
            unknown = set(item) - {"strategy", "params", "oracle"}
            if unknown:
                raise fail(f"{where}.{sorted(unknown)[0]}",
                           "unknown key (expected one of: oracle, params, strategy)")
            if not isinstance(item.get("strategy"), str):
                raise fail(f"{where}.strategy", "is missing (a strategy name)")
            params = item.get("params", {})
            if not isinstance(params, dict):
                raise fail(f"{where}.params", "must be a table of parameter values")
            if "oracle" in params:
                raise fail(f"{where}.params.oracle", "the oracle is granted beside params: "
                                                     "oracle = true")
            oracle = item.get("oracle", False)
            if not isinstance(oracle, bool):
                raise fail(f"{where}.oracle", f"must be true or false, not {oracle!r}")
            labels.append(format_label(item["strategy"],
                                       {**params, **({"oracle": True} if oracle else {})}))
        else:
            raise fail(where, f"must be a strategy spec or a table, not {item!r}")
    if len(set(labels)) != len(labels):
        dup = next(x for x in labels if labels.count(x) > 1)
        raise fail(key, f"variant {dup!r} is listed twice")
    return labels
