"""The conformance kit for plugin authors (a public module), as PettingZoo ships ``api_test``:
``check_strategy`` plays a strategy on every shipped arena for each team it declares, in the
isolation a tournament gives it, and says in plain words what is wrong.

    from tournament.testing import check_strategy

    def test_my_strategy_conforms():
        report = check_strategy(MyStrategy)
        assert report.ok, report.text()

``tournament check SPEC`` runs the same checks from the command line.
"""

from __future__ import annotations

import inspect
import random
import types
import typing
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from tournament.errors import RegistrationError, TournamentError
from tournament.game.arena import Arena
from tournament.game.record import MatchRecord
from tournament.game.team import Team
from tournament.params import parameters_of
from tournament.play.engines import play
from tournament.play.seats import DEFAULT_MEMORY_LIMIT, Recipe, probe
from tournament.play.simple import DEFAULT_TIME_LIMIT
from tournament.play.strategy import Strategy
from tournament.plugins.manager import shared_arena_registry, shared_strategy_registry
from tournament.plugins.registry import StrategyRegistry
from tournament.variant import parse_variant

SHIPPED_ARENAS = "tournament.arenas"
"""The plugin that registers the arenas shipped with the tool."""

OPPONENTS: Mapping[Team, str] = {Team.DEFENDER: "scripted", Team.ATTACKER: "greedy"}
"""Who plays the other side, by the team the checked strategy plays."""

SLOW_SHARE = 0.5
"""A step that takes more than this share of the time limit is reported as slow."""

PLAIN_TYPES = (int, float, bool, str)
"""Parameter types a spec can give (besides ``Literal[...]`` and unions of these)."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a strategy, in plain words."""

    kind: str
    """``docstring``, ``parameter``, ``registration``, ``start``, ``illegal_move``,
    ``strategy_error``, ``timeout``, ``crash``, ``nondeterministic`` or ``slow``."""
    message: str
    arena: str | None = None
    team: str | None = None

    def text(self) -> str:
        """The problem as one line."""
        where = ", ".join(x for x in (self.team, self.arena) if x)
        return f"{self.kind}{f' ({where})' if where else ''}: {self.message}"


@dataclass(frozen=True)
class Played:
    """How the strategy fared in one checked match."""

    arena: str
    team: str
    status: str
    steps: int
    mean_step_s: float
    max_step_s: float


@dataclass
class CheckReport:
    """What ``check_strategy`` found: the problems (none: it conforms) and the matches played."""

    strategy: str
    isolation: str
    time_limit: float | None
    problems: list[Problem] = field(default_factory=list)
    played: list[Played] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether no problem was found."""
        return not self.problems

    def text(self) -> str:
        """The problems, one a line (or a line saying there are none)."""
        if self.ok:
            return f"{self.strategy}: no problems in {len(self.played)} matches"
        lines = [f"{self.strategy}: {len(self.problems)} problem(s)"]
        return "\n".join(lines + [f"- {p.text()}" for p in self.problems])

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-ready data."""
        return {"strategy": self.strategy, "ok": self.ok, "isolation": self.isolation,
                "time_limit": self.time_limit,
                "problems": [asdict(p) for p in self.problems],
                "played": [asdict(p) for p in self.played]}


def check_strategy(
    strategy: str | type[Strategy],
    *,
    arenas: Sequence[str | Arena] | None = None,
    seed: int = 0,
    max_steps: int | None = None,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    isolation: str = "auto",
    memory_limit: int | None = DEFAULT_MEMORY_LIMIT,
    opponents: Mapping[Team, str] | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> CheckReport:
    """Check a strategy (a registered spec, or a class) as a tournament will play it.

    It plays the strategy on every arena (default: every shipped arena) for each team it
    declares, against ``opponents`` (default ``OPPONENTS``), twice with one seed (once if the
    first play ends in a fault), under ``isolation`` (``auto``: a class, or a plugin's
    strategy, plays in a process of its own). It reports illegal or missing moves, errors,
    time-outs, ended processes, matches that differ between the two plays, steps over half
    the time limit, undocumented or badly typed parameters, a docstring without a
    description line, and failure to start. Bad input (an unknown spec or arena) raises
    ``TournamentError``. ``progress`` is told, before each match, how many are done, of
    how many, and what is under way."""
    cls, recipes, label = _resolve(strategy)
    report = CheckReport(label, isolation, time_limit)
    report.problems += static_problems(cls)
    opponents = {**OPPONENTS, **(opponents or {})}
    registry = shared_strategy_registry()
    teams = cls.teams if isinstance(cls.teams, (tuple, list)) else ()
    if not teams:
        report.problems.append(Problem("registration", f"{cls.__name__}.teams does not name its "
                                       "teams as a tuple of Team members, so no match was "
                                       "played"))
    where = _arenas(arenas)
    total, done = len(teams) * len(where), 0
    for team in teams:
        try:
            recipe = recipes(team)
        except TournamentError as exc:
            report.problems.append(Problem("start", str(exc), team=team.value))
            done += len(where)
            continue
        enemy = registry.recipe(opponents[team], team.enemy)
        for arena in where:
            if progress is not None:
                progress(done, total, f"{team.value} on {arena.name}")
            done += 1
            _check_match(report, recipe, enemy, team, arena, seed,
                         {"max_steps": max_steps, "time_limit": time_limit,
                          "isolation": isolation, "memory_limit": memory_limit})
    return report


def _resolve(strategy: str | type[Strategy]) -> tuple[type[Strategy], Any, str]:
    """The class, a function of the team that makes its recipe, and its label."""
    if isinstance(strategy, str):
        registry = shared_strategy_registry()
        first = registry.recipe(strategy)  # checks the spec: bad input raises here
        cls = registry.get(parse_variant(strategy).name)
        return cls, lambda team: registry.recipe(strategy, team), first.label
    if not (isinstance(strategy, type) and issubclass(strategy, Strategy)):
        raise TournamentError(f"check_strategy takes a strategy spec or a Strategy subclass, "
                              f"not {strategy!r}")
    cls = strategy
    label = cls.name or cls.__name__
    # A class handed in directly is untrusted code, like any plugin's: not built in. One the
    # sandbox can import (defined at a module's top level) plays there; one made inside a
    # function can only play in this process.
    source = None
    if "<locals>" not in cls.__qualname__ and "." not in cls.__qualname__:
        source = (cls.__module__, cls.__qualname__)
    return cls, lambda team: Recipe(label, cls, builtin=False, source=source), label


def _arenas(arenas: Sequence[str | Arena] | None) -> list[Arena]:
    registry = shared_arena_registry()
    if arenas is None:
        return [registry.get(e.name) for e in registry if e.plugin == SHIPPED_ARENAS]
    return [a if isinstance(a, Arena) else registry.resolve(a) for a in arenas]


def static_problems(cls: type[Strategy]) -> list[Problem]:
    """What is wrong with the class itself: its registration, docstring and parameters."""
    problems = []
    try:
        StrategyRegistry().registrar("check")(cls)
    except RegistrationError as exc:
        problems.append(Problem("registration", str(exc)))
    own_doc = cls.__dict__.get("__doc__")
    if not (own_doc and own_doc.strip()):
        problems.append(Problem("docstring", f"{cls.__name__} has no docstring of its own: its "
                                "first line is the description `tournament strategies` shows"))
    elif not (lines := own_doc.strip().splitlines())[0].strip():
        problems.append(Problem("docstring", f"{cls.__name__}'s docstring has no description "
                                "line first"))
    elif (len(lines) > 1 and lines[1].strip()
          and not lines[0].rstrip().endswith((".", "!", "?", ")", ":"))):
        problems.append(Problem("docstring", f"{cls.__name__}'s description line breaks off "
                                f"mid-sentence ({lines[0].strip()!r}): `tournament strategies` "
                                "shows the first line alone; end it, with a blank line after"))
    problems += parameter_problems(cls)
    return problems


def parameter_problems(cls: type[Strategy]) -> list[Problem]:
    """Parameters without a default, a type a spec can give, a default of that type, or a
    line in the docstring's ``Parameters:`` section."""
    try:
        params = parameters_of(cls)
    except TypeError as exc:
        return [Problem("parameter", str(exc))]
    problems = []
    for p in params:
        where = f"{cls.__name__}: parameter {p.name!r}"
        if p.annotation is inspect.Parameter.empty:
            problems.append(Problem("parameter", f"{where} has no type annotation (int, float, "
                                    "bool, str or Literal[...])"))
        elif not _plain(p.annotation):
            problems.append(Problem("parameter", f"{where} is typed {p.type_name}, which a "
                                    "spec cannot give (int, float, bool, str or Literal[...])"))
        elif not _fits(p.default, p.annotation):
            problems.append(Problem("parameter", f"{where} defaults to {p.default!r}, which is "
                                    f"not of its type {p.type_name}"))
        if not p.doc:
            problems.append(Problem("parameter", f"{where} is undocumented: add a "
                                    f"'{p.name}: ...' line under 'Parameters:' in the class "
                                    "docstring"))
    return problems


def _plain(annotation: Any) -> bool:
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return True
    if origin in (typing.Union, types.UnionType):
        return all(a is type(None) or _plain(a) for a in typing.get_args(annotation))
    return annotation in PLAIN_TYPES


def _fits(value: Any, annotation: Any) -> bool:
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return value in typing.get_args(annotation)
    if origin is not None:  # a union
        return any(value is None if a is type(None) else _fits(value, a)
                   for a in typing.get_args(annotation))
    if annotation is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, annotation)


def _check_match(report: CheckReport, recipe: Recipe, enemy: Recipe, team: Team, arena: Arena,
                 seed: int, options: dict[str, Any]) -> None:
    """Play one arena twice for ``team`` (once if the first play ends in a fault;
    ``options``: ``play``'s keywords) and add what went wrong to the report."""
    where = {"arena": arena.name, "team": team.value}
    isolation, time_limit = options["isolation"], options["time_limit"]
    steps = options["max_steps"] or arena.max_steps
    fault = probe(recipe, isolation, [(arena, steps)], team=team)
    if fault:
        report.problems.append(Problem("start", f"cannot start under isolation={isolation!r}: "
                                       f"{fault}", **where))
        return
    seats = {team: recipe, team.enemy: enemy}
    records = []
    for twice in range(2):
        with _global_random_state(twice):
            records.append(play(arena, seats[Team.DEFENDER], seats[Team.ATTACKER], seed,
                                **options))
        if records[0].status != "normal":  # a fault: nothing for a second play to compare
            break
    first = records[0]
    times = first.planning_time[team.value] or [0.0]
    report.played.append(Played(arena.name, team.value, first.status, first.steps,
                                sum(times) / len(times), max(times)))
    if first.status != "normal":
        if first.at_fault == team.value:
            report.problems.append(Problem(first.status, _plain_message(first), **where))
        else:
            report.problems.append(Problem("opponent", f"the match ended early ({first.status}) "
                                           f"through the opponent: {first.message}", **where))
        return
    if _play(records[0]) != _play(records[1]):
        report.problems.append(Problem("nondeterministic", f"two matches with seed {seed} "
                                       "differ: draw random numbers from self.rng only, and "
                                       "keep no state between matches", **where))
    if time_limit is not None and max(times) > SLOW_SHARE * time_limit:
        report.problems.append(Problem("slow", f"its slowest step took {max(times):.3f} s, more "
                                       f"than {SLOW_SHARE:.0%} of the {time_limit:g} s limit "
                                       f"(mean {sum(times) / len(times):.3f} s)", **where))


@contextmanager
def _global_random_state(k: int) -> Iterator[None]:
    """Global random states of this process seeded by ``k`` (restored after): a strategy that
    draws from them instead of ``self.rng`` plays differently each time, in this process and
    in one forked from it. (``random`` reseeds itself in every forked child; numpy's global
    state in a child of another process is that process's, the same for both plays.)"""
    kept = random.getstate(), np.random.get_state()
    random.seed(_GLOBAL_SEED + k)
    np.random.seed(_GLOBAL_SEED + k)
    try:
        yield
    finally:
        random.setstate(kept[0])
        np.random.set_state(kept[1])


_GLOBAL_SEED = 7_919


def _plain_message(record: MatchRecord) -> str:
    """What the engine said: its first line, and where the strategy's own code raised (the
    traceback's last frame line)."""
    message = (record.message or "").strip().splitlines()
    words = {"illegal_move": "an illegal or missing move",
             "strategy_error": "it raised an error",
             "timeout": "a step ran over the time limit",
             "crash": "its process ended"}.get(record.status, record.status)
    frames = [line.strip() for line in message[1:] if line.lstrip().startswith('File "')]
    where = f" ({frames[-1]})" if frames else ""
    return f"{words} at step {record.steps}: {message[0] if message else 'no message'}{where}"


def _play(record: MatchRecord) -> tuple[Any, ...]:
    """A match's play, without its timings: what must repeat for one seed."""
    return (record.status, record.end, record.steps, record.defender_positions,
            record.attacker_positions, [e.to_dict() for e in record.events])
