"""The strategy interface: what every planner, built-in or plugin, implements."""

from __future__ import annotations

import enum
import inspect
import re
import typing
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from tournament.arena import Arena


class Team(enum.StrEnum):
    """The two sides of a match."""

    DEFENDER = "defender"
    ATTACKER = "attacker"

    @property
    def enemy(self) -> Team:
        """The other team."""
        return Team.ATTACKER if self is Team.DEFENDER else Team.DEFENDER


@dataclass(frozen=True)
class Observation:
    """What a strategy is told at the start of each step (arrays are read-only)."""

    step: int
    """Steps played so far (0 on the first call)."""
    own: np.ndarray
    """Sector of each own unit, in unit order."""
    own_active: np.ndarray
    """Which own units are still active (defenders always are)."""
    enemy: np.ndarray
    """Sector of each enemy unit."""
    enemy_active: np.ndarray
    """Which enemy units are still active."""
    enemy_prev: np.ndarray
    """Sector of each enemy unit one step earlier (equal to ``enemy`` on the first step)."""
    own_prev: np.ndarray
    """Sector of each own unit one step earlier (equal to ``own`` on the first step)."""


class Decision(NamedTuple):
    """A strategy's answer to one step: a destination per own unit and optional figures."""

    destinations: Sequence[int] | np.ndarray
    """One destination sector per own unit, in unit order; entries of inactive units are ignored."""
    figures: dict[str, Any] | None = None
    """Whatever the strategy reports about its step (LP build/solve time, LP size, ...)."""


@dataclass(frozen=True)
class Parameter:
    """One keyword parameter of a strategy: a tournament can vary it."""

    name: str
    annotation: Any
    default: Any
    doc: str = ""

    @property
    def type_name(self) -> str:
        """The parameter's type as text, e.g. ``int`` or ``'all' | 'ends'``."""
        ann = self.annotation
        if typing.get_origin(ann) is typing.Literal:
            return " | ".join(repr(a) for a in typing.get_args(ann))
        if isinstance(ann, type):
            return ann.__name__
        return str(ann).replace("typing.", "")

    def to_dict(self) -> dict[str, Any]:
        """The parameter as a JSON-ready dict."""
        return {"name": self.name, "type": self.type_name, "default": self.default,
                "doc": self.doc}


class Strategy:
    """Base class of every strategy.

    A subclass sets ``name`` (how tournaments and the command line call it), ``teams`` (the
    sides it can play) and a docstring whose first line describes it. Its parameters are the
    keyword arguments of ``__init__``, each with a type annotation and a default; a
    ``Parameters:`` section of the class docstring (``name: text`` lines) documents them.

    In a match the engine calls ``start`` once and then ``step`` once per step.
    """

    name: ClassVar[str] = ""
    teams: ClassVar[tuple[Team, ...]] = (Team.DEFENDER, Team.ATTACKER)

    arena: Arena
    team: Team
    rng: np.random.Generator
    params: dict[str, Any]

    def __new__(cls, *args: Any, **kwargs: Any) -> Strategy:
        """Record the keyword arguments the strategy was made with."""
        self = super().__new__(cls)
        if args:
            raise TypeError(f"{cls.__name__} takes keyword parameters only")
        names = {p.name for p in cls.parameters()}
        bound = inspect.signature(cls.__init__).bind(self, **kwargs)
        bound.apply_defaults()
        self.params = {k: v for k, v in bound.arguments.items() if k in names}
        return self

    def start(self, arena: Arena, team: Team, rng: np.random.Generator) -> None:
        """Called once before the first step; the default keeps the three on ``self``."""
        self.arena = arena
        self.team = team
        self.rng = rng

    def step(self, obs: Observation) -> Decision | Sequence[int] | np.ndarray:
        """Return a destination per own unit (or a ``Decision`` carrying figures too)."""
        raise NotImplementedError

    # -- description ----------------------------------------------------------------------

    @classmethod
    def summary(cls) -> str:
        """The first line of the class docstring."""
        doc = inspect.getdoc(cls) or ""
        return doc.strip().splitlines()[0].replace("``", "") if doc.strip() else ""

    @classmethod
    def parameters(cls) -> list[Parameter]:
        """The strategy's keyword parameters, with types, defaults and docs."""
        sig = inspect.signature(cls.__init__)
        try:
            hints = typing.get_type_hints(cls.__init__)
        except Exception:  # an unresolvable annotation: fall back to the raw text
            hints = {}
        docs = _param_docs(inspect.getdoc(cls) or "")
        params = []
        for p in sig.parameters.values():
            if p.name == "self" or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                continue
            if p.default is inspect.Parameter.empty:
                raise TypeError(f"{cls.__name__}: parameter {p.name!r} needs a default")
            params.append(
                Parameter(p.name, hints.get(p.name, p.annotation), p.default, docs.get(p.name, ""))
            )
        return params

    @property
    def label(self) -> str:
        """The variant's name as written on a command line: ``name`` or ``name:k=v,...``."""
        from tournament.variant import format_label

        defaults = {p.name: p.default for p in self.parameters()}
        changed = {k: v for k, v in self.params.items() if defaults.get(k, object()) != v}
        return format_label(self.name, changed)


def _param_docs(doc: str) -> dict[str, str]:
    """Parse ``name: text`` lines of a ``Parameters:`` docstring section."""
    docs: dict[str, str] = {}
    lines = doc.splitlines()
    if "Parameters:" not in (line.strip() for line in lines):
        return docs
    start = [line.strip() for line in lines].index("Parameters:") + 1
    indent = None
    current = None
    for line in lines[start:]:
        if not line.strip() or not line[0].isspace():
            break
        depth = len(line) - len(line.lstrip())
        indent = depth if indent is None else indent
        match = re.match(r"(\w+):\s*(.*)", line.strip())
        if depth == indent and match:
            current = match.group(1)
            docs[current] = match.group(2)
        elif current:
            docs[current] = f"{docs[current]} {line.strip()}"
    return docs
