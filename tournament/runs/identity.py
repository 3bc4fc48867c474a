"""Match identity: a digest of everything that can change a match's result, so that a match
stored once, in any run of a database, is never played again.

A match's identity holds the arena's content digest (geometry, setup, rules after the
tournament's overrides, its engine and step limit), both variants' labels as the registry
writes them, the code that plays each (the tool's version and the versions of the libraries
that solve its LPs; for a plugin, its distribution's version, with the digest of its
package's sources where it is installed editable, or the digest of its source file where it
is not installed), where each plays (in the engine's process or one of its
own) and with how much memory, the tournament's rule overrides, engine, time limit and step
limit, and the match seed.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import inspect
import json
import sys
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

import tournament
from tournament.choices import MATCH_BUDGET
from tournament.game.engine_options import engine_from_spec
from tournament.game.team import Team
from tournament.variant import parse_variant

IDENTITY_FORMAT = 2
"""Bumped when what goes into an identity, or how a result is scored, changes (every stored
match then plays again). 2: a match's digest joins its parts' digests; also the first after
the forfeit rule, so matches scored before it are not reused."""

SOLVER_DISTRIBUTIONS = ("numpy", "scipy", "ortools")
"""Libraries whose version can change a match (they compute the LP plans and distances)."""


@cache
def _distributions() -> Mapping[str, list[str]]:
    return importlib.metadata.packages_distributions()


def _version(dist: str) -> str | None:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def tool_version() -> dict[str, str | None]:
    """The tool's version and those of the libraries that compute its plans."""
    return {"tournament": tournament.__version__,
            **{dist: _version(dist) for dist in SOLVER_DISTRIBUTIONS}}


def _file_digest(path: str | None) -> str | None:
    if not path:
        return None
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    except OSError:
        return None


def _editable(dist: str) -> bool:
    """Whether distribution ``dist`` is installed editable (``pip install -e``): its code can
    change under one version."""
    try:
        text = importlib.metadata.distribution(dist).read_text("direct_url.json")
        return bool(text and json.loads(text).get("dir_info", {}).get("editable"))
    except (importlib.metadata.PackageNotFoundError, ValueError, AttributeError):
        return False


@cache
def _sources_digest(top: str) -> str | None:
    """The digest of the Python sources of top-level package (or module) ``top``: each file's
    path within it and content, in path order."""
    spec = sys.modules.get(top)
    path = getattr(spec, "__file__", None)
    if not path:
        return None
    where = Path(path)
    files = sorted(where.parent.rglob("*.py")) if where.name == "__init__.py" else [where]
    digest = hashlib.sha256()
    try:
        for file in files:
            digest.update(f"{file.relative_to(where.parent)}\0".encode())
            digest.update(file.read_bytes())
    except OSError:
        return None
    return digest.hexdigest()[:16]


def code_version(cls: type) -> str:
    """The version of the code a strategy class comes from: ``tournament VERSION`` for the
    tool's own, ``DIST VERSION`` for an installed plugin (found through
    ``importlib.metadata.packages_distributions``; installed editable, with the digest of its
    package's sources, so that an edit plays again under one version), else the digest of
    its module's source file (a plugin module on the path but not installed: an edit of it
    plays again)."""
    module = getattr(cls, "__module__", "") or ""
    top = module.partition(".")[0]
    if top == "tournament":
        return f"tournament {tournament.__version__}"
    dists = sorted(_distributions().get(top, ()))
    versions = [f"{d} {v}" for d in dists if (v := _version(d)) is not None]
    own = set(_distributions().get("tournament", ()))  # the built-ins' distribution
    if versions and not own & set(dists) and any(_editable(d) for d in dists):
        versions.append(f"{top} source {_sources_digest(top) or 'unread'}")
    if versions:
        return ", ".join(versions)
    try:
        source = inspect.getsourcefile(cls) or getattr(sys.modules.get(module), "__file__", None)
    except TypeError:
        source = None
    digest = _file_digest(source)
    return f"{module} source {digest}" if digest else f"{module} (unversioned)"


def _files_in(params: dict[str, Any]) -> dict[str, str]:
    """The digest of each parameter value that names an existing file (a policy's weights):
    its content is part of what plays."""
    out = {}
    for key, value in params.items():
        if isinstance(value, str) and ("/" in value or "." in value):
            path = Path(value)
            if path.is_file():
                out[key] = _file_digest(str(path)) or ""
    return out


def strategy_part(registry: Any, spec: str, team: Any, isolation: str,
                  memory_limit: int) -> dict[str, Any]:
    """What a strategy brings to the identity of each match it plays: its label as the
    registry writes it, the version of its code, and where it plays (and with how much
    memory, when that is in a process of its own)."""
    recipe = registry.recipe(spec, team)
    variant = parse_variant(spec)
    cls = registry.get(variant.name)
    isolated = recipe.isolated(isolation)
    return {"label": recipe.label, "code": code_version(cls), "files": _files_in(variant.params),
            "isolated": isolated, "memory_limit": memory_limit if isolated else None}


def base_part(config: Any) -> dict[str, Any]:
    """What every match of a configuration shares: the identity's format, the tool's
    versions, the rule overrides, time limit and step limit."""
    return {"format": IDENTITY_FORMAT, "tool": tool_version(), "rules": dict(config.rules),
            "time_limit": config.time_limit, "max_steps": config.max_steps,
            **({"match_budget": config.match_budget}
               if config.match_budget != MATCH_BUDGET else {})}


def arena_part(arena: Any, engine: Any) -> str:
    """What an arena brings: its content digest (rules applied) and the engine its matches
    play on, with every parameter (the tournament's, else the arena's own)."""
    kind, params = engine_from_spec(engine if engine is not None else (arena.engine or None))
    return digest_of(arena.digest, kind, params)


def digest_of(*parts: Any) -> str:
    """The digest of JSON-ready parts (32 hex digits)."""
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


class Identities:
    """The identities of a configuration's matches, each part computed once (``arena``:
    the arena of a spec, the configuration's rules applied)."""

    def __init__(self, config: Any, registry: Any, arena: Any) -> None:
        self.base = digest_of(base_part(config))
        self.arenas = {spec: arena_part(arena(spec), config.engine) for spec in config.arenas}
        self.strategies = {}
        for team, specs in ((Team.DEFENDER, config.defenders), (Team.ATTACKER, config.attackers)):
            for spec in specs:
                self.strategies[(team.value, spec)] = digest_of(strategy_part(
                    registry, spec, team, config.isolation, config.memory_limit))

    def of(self, arena: str, defender: str, attacker: str, seed: int) -> str:
        """The identity of one match (its parts are digests already: joined, not dumped)."""
        text = (f"{self.base}|{self.arenas[arena]}|{self.strategies[('defender', defender)]}|"
                f"{self.strategies[('attacker', attacker)]}|{int(seed)}")
        return hashlib.sha256(text.encode()).hexdigest()[:32]
