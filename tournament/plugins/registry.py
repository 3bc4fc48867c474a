"""Host-owned registries that plugins fill through the ``register_*`` hooks."""

from __future__ import annotations

import dataclasses
import os
import re
import sys
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

from tournament.errors import RegistrationError, SpecError, TournamentError
from tournament.game.arena import Arena, plain_arena
from tournament.game.arena_file import arena_from_text, load_arena_file
from tournament.game.team import Team
from tournament.params import Configurable, parameters_of
from tournament.planning.predictor import Predictor
from tournament.play.sandbox import expose
from tournament.play.seats import BUILTIN_PLUGIN, Recipe
from tournament.play.strategy import Strategy
from tournament.text import did_you_mean
from tournament.variant import Variant, coerce, format_label, parse_variant

DISABLE_AUTOLOAD_ENV = "TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD"
"""Set to a non-empty value to skip plugins installed by entry point (the tests do)."""


@dataclass(frozen=True)
class Entry:
    """One registered item and the plugin it came from."""

    name: str
    obj: Any
    plugin: str


NAME = re.compile(r"[A-Za-z][A-Za-z0-9_.-]{0,63}")
"""What a registered name may be: safe in a spec, a file name and a terminal."""


class Registry:
    """Names to registered items; a second item under a taken name is refused."""

    kind = "item"

    def __init__(self) -> None:
        self._entries: dict[str, Entry] = {}

    def add(self, name: str, obj: Any, plugin: str) -> None:
        """Register ``obj`` under ``name`` for ``plugin``; duplicates raise RegistrationError."""
        if not isinstance(name, str) or not NAME.fullmatch(name):
            raise RegistrationError(
                f"plugin {plugin!r} registered a {self.kind} with an invalid name {name!r} "
                "(a letter, then up to 63 letters, digits, '_', '-' or '.')"
            )
        if name in self._entries:
            first = self._entries[name].plugin
            raise RegistrationError(
                f"{self.kind} {name!r} is registered twice: by plugin {first!r} and by "
                f"plugin {plugin!r}"
            )
        self._entries[name] = Entry(name, obj, plugin)

    def registrar(self, plugin: str) -> Callable[..., None]:
        """The ``register`` callable handed to one plugin's hook implementation."""
        raise NotImplementedError

    def entry(self, name: str) -> Entry:
        """The entry called ``name``; an unknown name lists what exists."""
        try:
            return self._entries[name]
        except KeyError:
            raise SpecError(self.unknown(name)) from None

    def unknown(self, name: str, names: list[str] | None = None, whose: str = "") -> str:
        """The message for an unknown name, with close matches and the full list (of
        ``names``, ``whose`` names they are, where only some can be meant)."""
        names = self.names() if names is None else names
        hint = did_you_mean(name, names, n=3)
        if os.environ.get(DISABLE_AUTOLOAD_ENV):
            hint += f" (installed plugins are switched off: {DISABLE_AUTOLOAD_ENV} is set)"
        elif not hint:
            hint = (" (a plugin's? install its package, whose pyproject.toml names its module "
                    "under [project.entry-points.tournament], or name its module or .py file "
                    "in TOURNAMENT_PLUGINS)")
        return f"unknown {self.kind} {name!r}{hint}; {whose}registered: {', '.join(names)}"

    def names(self) -> list[str]:
        """All registered names, sorted."""
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[Entry]:
        return iter(self._entries[n] for n in self.names())

    def __len__(self) -> int:
        return len(self._entries)


class ClassRegistry(Registry):
    """Registered classes of one base (strategies, predictors), checked as they come in."""

    def base(self) -> type[Configurable]:
        """The class every registered one must derive from."""
        raise NotImplementedError

    def registrar(self, plugin: str) -> Callable[..., None]:
        """``register(cls, name=None)`` for one plugin."""
        base = self.base()

        def register(cls: type[Configurable], name: str | None = None) -> None:
            if not (isinstance(cls, type) and issubclass(cls, base)):
                raise RegistrationError(
                    f"plugin {plugin!r} registered {cls!r}, which is not a {base.__name__} "
                    "subclass"
                )
            try:
                parameters_of(cls)
            except TypeError as exc:
                raise RegistrationError(f"plugin {plugin!r}: {exc}") from None
            if fault := self.fault(cls):
                raise RegistrationError(f"plugin {plugin!r} registered {cls.__name__}, which "
                                        f"{fault}")
            self.add(name or cls.name, cls, plugin)

        return register

    def fault(self, cls: type[Configurable]) -> str | None:
        """What keeps a class of the right base from being registered, or None: here, that
        it names the teams it plays or predicts as ``Team`` members."""
        teams = getattr(cls, "teams", None)
        if isinstance(teams, property):  # the instance's, known once it is made
            return None
        if not isinstance(teams, (tuple, list)) or not teams or not all(
                isinstance(t, Team) for t in teams):
            return (f"has teams = {teams!r}: it must name its teams, e.g. (Team.DEFENDER,) "
                    "or (Team.DEFENDER, Team.ATTACKER)")
        return None


class StrategyRegistry(ClassRegistry):
    """Strategy classes by name."""

    kind = "strategy"
    foreign_parts: Mapping[str, Entry] = MappingProxyType({})
    """Plugin parts (predictors) by name, that a built-in strategy's spec may name: a variant
    that names one runs plugin code, so it is not trusted as the tool's own (and that code
    counts in its matches' identity)."""

    def base(self) -> type[Configurable]:
        """Strategies derive from ``Strategy``."""
        return Strategy

    def get(self, name: str) -> type[Strategy]:
        """The strategy class called ``name``."""
        return self.entry(name).obj

    def fault(self, cls: type[Configurable]) -> str | None:
        """A strategy names its teams (as data: they are read before any is made) and defines
        ``step``."""
        if isinstance(getattr(cls, "teams", None), property):
            return ("has teams as a property: a strategy names the sides it may play as a "
                    "tuple, e.g. (Team.DEFENDER,) or (Team.DEFENDER, Team.ATTACKER)")
        if fault := super().fault(cls):
            return fault
        if getattr(cls, "step", None) is Strategy.step:
            return "defines no step(obs): a strategy's step returns its units' destinations"
        return None

    def create(self, spec: str | Variant, team: Team | None = None) -> Strategy:
        """A strategy instance from ``NAME[:k=v,...]``, its parameters checked."""
        variant = parse_variant(spec) if isinstance(spec, str) else spec
        return instantiate(self._playing(variant.name, team).obj, variant, self.kind)

    def _playing(self, name: str, team: Team | None) -> Entry:
        """The entry called ``name``, refused if it cannot play ``team``."""
        if team is not None and name not in self:  # only that team's strategies can be meant
            names = [e.name for e in self if team in e.obj.teams]
            raise SpecError(self.unknown(name, names, f"{team.value}s "))
        entry = self.entry(name)
        if team is not None and team not in entry.obj.teams:
            sides = " or ".join(t.value for t in entry.obj.teams)
            raise SpecError(f"strategy {name!r} plays {sides}, not {team.value}")
        return entry

    def recipe(self, spec: str | Variant, team: Team | None = None) -> Recipe:
        """How to make the variant where it plays: its name and parameter types are checked
        here, its constructor runs only there. ``oracle=true`` in the spec is not a parameter
        but the grant of the enemy's script."""
        variant = parse_variant(spec) if isinstance(spec, str) else spec
        params, oracle = _granted(variant)
        entry = self._playing(variant.name, team)
        cls = entry.obj
        plain = Variant(variant.name, params)
        check_parameters(cls, plain, self.kind)
        label = format_label(variant.name, {**params, **({ORACLE_KEY: True} if oracle else {})})
        kind = self.kind
        for value in params.values():  # files a spec names: the sandbox lets them be read
            if isinstance(value, str) and len(value) < 4096:
                for candidate in {value, value.rsplit(":", 1)[0]}:
                    for path in named_files(candidate):
                        expose(path)
        trusted = (entry.plugin == BUILTIN_PLUGIN and not getattr(cls, "runs_user_code", False)
                   and not any(part in label for part in self.foreign_parts))
        return Recipe(label, lambda: instantiate(cls, plain, kind), oracle=oracle,
                      builtin=trusted, spec=label)

    def parts_named(self, label: str) -> list[Entry]:
        """The plugin parts (``foreign_parts``) a variant's label names, by name order."""
        tokens = set(re.findall(r"[A-Za-z][A-Za-z0-9_.-]*", label))
        return [self.foreign_parts[n] for n in sorted(tokens & set(self.foreign_parts))]

    def canonical(self, spec: str, team: Team | None = None) -> str:
        """The label of the variant ``spec`` makes, its parameters at their default values
        left out: two specs of one variant (``drone`` and ``drone:speed=1``) have one."""
        variant = parse_variant(spec)
        params, oracle = _granted(variant)
        cls = self._playing(variant.name, team).obj
        values = check_parameters(cls, Variant(variant.name, params), self.kind)
        defaults = {p.name: p.default for p in parameters_of(cls)}
        changed = {k: v for k, v in values.items() if defaults.get(k, object()) != v}
        return format_label(variant.name, changed | ({ORACLE_KEY: True} if oracle else {}))


def _granted(variant: Variant) -> tuple[dict[str, Any], bool]:
    """A strategy variant's parameters, and whether it is granted the oracle (``oracle=true``:
    not a parameter)."""
    params = dict(variant.params)
    oracle = params.pop(ORACLE_KEY, False)
    if not isinstance(oracle, bool):
        raise SpecError(f"strategy {variant.label!r}: oracle must be true or false, not "
                        f"{oracle!r}")
    return params, oracle


def named_files(text: str) -> list[str]:
    """The files a spec's value names: a path, or a dotted module found on ``sys.path``
    (its top-level package's folder), looked up without importing anything."""
    if not text:
        return []
    if os.path.isfile(text):
        return [text]
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", text):
        return []
    parts = text.split(".")
    for root in sys.path:
        base = os.path.join(root or ".", *parts)
        for file in (base + ".py", os.path.join(base, "__init__.py")):
            if os.path.isfile(file):
                return [os.path.join(root or ".", parts[0]) if len(parts) > 1 else file]
    return []


ORACLE_KEY = "oracle"
"""The reserved spec key that grants a strategy the enemy's script."""


def check_parameters(cls: type[Configurable], variant: Variant, kind: str) -> dict[str, Any]:
    """The variant's parameter values, each name and value checked against its annotation."""
    params = {p.name: p for p in parameters_of(cls)}
    values = {}
    for key, value in variant.params.items():
        if key not in params:
            known = ", ".join(params) or "none"
            raise SpecError(f"{kind} {variant.name!r} has no parameter {key!r}"
                            f"{did_you_mean(key, list(params))} (parameters: {known})")
        values[key] = coerce(value, params[key].annotation, f"{variant.name}:{key}")
    return values


def instantiate(cls: type[Configurable], variant: Variant, kind: str) -> Any:
    """``cls(**params)`` with every parameter name and value checked against its annotation."""
    values = check_parameters(cls, variant, kind)
    try:
        return cls(**values)
    except (ValueError, TypeError) as exc:
        raise SpecError(f"{kind} {variant.label!r}: {exc}") from None


class PredictorRegistry(ClassRegistry):
    """Predictor classes by name."""

    kind = "predictor"

    def base(self) -> type[Configurable]:
        """Predictors derive from ``Predictor``."""
        return Predictor

    def fault(self, cls: type[Configurable]) -> str | None:
        """A predictor names the teams it predicts and defines ``schedule`` or ``predict``."""
        if fault := super().fault(cls):
            return fault
        if (getattr(cls, "schedule", None) is Predictor.schedule
                and getattr(cls, "predict", None) is Predictor.predict):
            return ("defines neither schedule() (its feedback matrices) nor predict() (the "
                    "occupancy itself)")
        return None

    def create(self, spec: str | Variant) -> Any:
        """A predictor instance from ``NAME[:k=v,...]``, its parameters checked."""
        variant = parse_variant(spec) if isinstance(spec, str) else spec
        return instantiate(self.entry(variant.name).obj, variant, self.kind)


class ArenaText(NamedTuple):
    """An arena file's text a plugin registered as a resource, and where it came from."""

    text: str
    where: str


class ArenaRegistry(Registry):
    """Arenas by name: files (loaded on first use) or ready Arena objects."""

    kind = "arena"

    def __init__(self) -> None:
        super().__init__()
        self._loaded: dict[str, Arena] = {}

    def registrar(self, plugin: str) -> Callable[..., None]:
        """``register(path_or_arena, name=None)`` for one plugin."""

        def register(source: str | Path | Arena, name: str | None = None) -> None:
            if isinstance(source, Arena):
                self.add(name or source.name, source, plugin)
                return
            if isinstance(source, (str, os.PathLike)):
                path = Path(source)  # a plain Path, whatever the plugin's class
                self.add(name or path.stem, path, plugin)
                return
            if not hasattr(source, "read_text"):
                raise RegistrationError(
                    f"plugin {plugin!r} registered {source!r}, which is not an arena: give an "
                    "Arena, or the path of an arena .toml file")
            # A resource (importlib.resources): its text is read now, as the plugin registers
            # it, and kept as data; no method of its object is called later.
            text, where = source.read_text(encoding="utf-8"), str(source)
            if type(text) is not str or type(where) is not str:
                raise RegistrationError(f"plugin {plugin!r} registered an arena whose "
                                        "read_text() gave no text")
            self.add(name or Path(where).stem, ArenaText(text, where), plugin)

        return register

    def get(self, name: str) -> Arena:
        """The arena called ``name``, loaded and validated on first use."""
        if name not in self._loaded:
            entry = self.entry(name)
            obj = entry.obj
            if isinstance(obj, Arena):
                # A plugin's arena is data: the engine plays on a plain Arena rebuilt from its
                # fields, never on the plugin's object (whose methods are the plugin's code).
                self._loaded[name] = plain_arena(obj, f"plugin {entry.plugin!r}, arena {name!r}")
            elif isinstance(obj, ArenaText):
                self._loaded[name] = arena_from_text(obj.text, source=obj.where,
                                                     default_name=name)
            else:
                self._loaded[name] = arena_from_text(obj.read_text(encoding="utf-8"),
                                                     source=str(obj), default_name=name)
            if self._loaded[name].name != name:
                # Called as registered: a record names it so, and is looked up by it (a name
                # of the plugin's own, any text, would reach pages, plots and terminals too).
                self._loaded[name] = dataclasses.replace(self._loaded[name], name=name)
        return self._loaded[name]

    def resolve(self, name_or_path: str) -> Arena:
        """A registered arena by name, or an arena file by path."""
        if name_or_path in self:
            return self.get(name_or_path)
        path = Path(name_or_path)
        if path.suffix == ".toml" or path.exists() or "/" in name_or_path:
            return load_arena_file(path)
        raise SpecError(self.unknown(name_or_path) + " (or give a path to an arena .toml file)")

    def describe(self, name: str) -> Arena | TournamentError:
        """The arena, or the error that loading it gave."""
        try:
            return self.get(name)
        except TournamentError as exc:
            return exc
