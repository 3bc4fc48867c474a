"""What the commands share: argument types and options, checks of strategies, summaries."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Callable

from tournament.choices import (
    DEFAULT_DB,
    DEFAULT_MEMORY_LIMIT,
    ISOLATIONS,
    MATCH_BUDGET,
    status_kind,
)
from tournament.errors import SpecError
from tournament.limits import MAX_SEED, MAX_TIME_LIMIT

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any

    from rich.console import Console
    from rich.progress import Progress

    from tournament.game.team import Team
    from tournament.play.seats import Recipe
    from tournament.runs.store import Run


class _Deferred:
    """A Rich ``Console`` made at its first use."""

    def __init__(self, options: dict[str, Any]) -> None:
        self._options = options
        self._console: Console | None = None

    def made(self) -> Console:
        """The console, made now if it was not yet."""
        if self._console is None:
            from rich.console import Console

            self._console = Console(**{"emoji": False, **self._options})
        return self._console

    def __getattr__(self, name: str) -> Any:
        if name in ("_options", "_console"):  # its own, before __init__ ran (copy, pickle)
            raise AttributeError(name)
        return getattr(self.made(), name)

    def __enter__(self) -> Console:  # what Rich's Live and Progress do with their console
        return self.made().__enter__()

    def __exit__(self, *exc: Any) -> None:
        self.made().__exit__(*exc)


def deferred_console(**options: Any) -> Console:
    """A command's ``Console(**options)``, made (and Rich loaded) at its first use: ``play``
    loads Rich while its match is played. Emoji codes are left as written (``:ring:`` in a
    plugin's name or text is not shown as an emoji)."""
    return _Deferred(options)  # type: ignore[return-value]


def finite(value: Any) -> Any:
    """``value`` with every non-finite float as None (JSON has no NaN: ``--json`` readers such
    as ``jq`` refuse it)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    return value


def json_text(value: Any, indent: int | None = None) -> str:
    """``value`` as strict JSON (non-finite numbers as null)."""
    import json  # here, not at the top: --help stays fast
    try:
        return json.dumps(value, indent=indent, allow_nan=False)
    except ValueError:
        return json.dumps(finite(value), indent=indent, allow_nan=False)


def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: a whole number from ``low`` to ``high``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value}: must be at least {low}"
                                             if high >= 2**31 else
                                             f"{value} is not from {low} to {high}")
        return value

    return parse


non_negative_int = bounded_int(0, MAX_SEED)


def tournament_seed(text: str) -> int:
    """A tournament seed: an integer, or ``random`` for one nobody can guess (63 random bits)."""
    if text.strip().lower() == "random":
        import secrets

        return secrets.randbits(63)
    return non_negative_int(text)


SEED_HELP = ("the tournament seed: an integer, or 'random' for one no strategy can guess (for "
             "a public ladder: a small seed lets a strategy rebuild its match's seed by trial; "
             "see the trust page); it is kept with the run")
positive_int = bounded_int(1, MAX_SEED)


def seconds(text: str) -> float | None:
    """A ``--time-limit`` value in seconds; None (no limit) for none, off or 0."""
    if text.lower() in ("none", "off"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if value == 0:
        return None
    if not 0 < value <= MAX_TIME_LIMIT:
        raise argparse.ArgumentTypeError(f"{text} is not a number of seconds above 0 and at most "
                                         f"{MAX_TIME_LIMIT:g} (or none, or 0: no limit)")
    return value


def budget_argument(parser: argparse.ArgumentParser, default: float | str | None) -> None:
    """``--match-budget``: the seconds each strategy may think over one whole match (a
    ``default`` of ``argparse.SUPPRESS``: no attribute unless given)."""
    parser.add_argument("--match-budget", type=seconds, default=default, metavar="SECONDS",
                        help="seconds each strategy may think over one whole match, its CPU "
                             f"between steps counted when isolated, or none (default "
                             f"{MATCH_BUDGET:g})")




def db_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--db", default=os.environ.get("TOURNAMENT_DB") or DEFAULT_DB,
                        help=f"SQLite results database (default {DEFAULT_DB}, or "
                             "$TOURNAMENT_DB)")


def isolation_arguments(parser: argparse.ArgumentParser, default: str | None = "auto") -> None:
    parser.add_argument(
        "--isolation", choices=ISOLATIONS, default=default,
        help="where strategies play: auto (the tool's own in the engine's process; a plugin's, "
             "or a built-in with a plugin part, in the sandbox: bubblewrap where installed, "
             "else the strongest fence the machine gives), sandbox (every strategy in the "
             "sandbox; refused without bubblewrap), process (every strategy in a sandbox child, "
             "as the machine allows), or none (all in the engine's process) (default auto)")
    parser.add_argument("--memory-limit", type=bounded_int(64, 1 << 20), default=None,
                        metavar="MIB",
                        help="memory an isolated strategy may allocate "
                             f"(default {DEFAULT_MEMORY_LIMIT} MiB)")


def recipes(args: argparse.Namespace, arena: Any, *teams: tuple[str, Team]) -> list[Recipe]:
    """The strategies of a command, each checked where it will play, on its arena."""
    # here, not at the top: --help stays fast
    from tournament.play.sandbox import refusal
    from tournament.play.seats import probe
    from tournament.plugins.manager import strategy_registry

    strategies = strategy_registry()
    if why := refusal(args.isolation):
        raise SpecError(f"--isolation: {why}")
    max_steps = getattr(args, "max_steps", None) or arena.max_steps
    out = []
    for spec, team in teams:
        recipe = strategies.recipe(spec, team)
        fault = probe(recipe, args.isolation, [(arena, max_steps)], team=team)
        if fault:
            raise SpecError(fault)
        out.append(recipe)
    return out


def same_variant(team: Team | None = None) -> Callable[[str], str]:
    """A spec's variant as the registry writes it, its defaults left out (``drone:speed=1``
    is ``drone``); a spec the registry refuses, as written (a run's check names its fault)."""
    # here, not at the top: --help stays fast
    from tournament.plugins.manager import strategy_registry

    registry = strategy_registry()

    def variant(spec: str) -> str:
        try:
            return registry.canonical(spec, team)
        except SpecError:
            return spec

    return variant


def standing_run(runs: list[Run]) -> Run | None:
    """The run additions are made to by default: the latest finished one that no league
    played (a league's run, or a run cut short, is no tournament to enter), else the latest
    that no league played; None where leagues played every run."""
    entered = [r for r in runs if not r.league]
    finished = [r for r in entered if r.finished]
    return (finished or entered)[-1] if entered else None


def changed_note(run: str, changed: list[tuple[str, str]]) -> str:
    """What to say of a run's pairings stored from other code than would play them now."""
    # here, not at the top: --help stays fast
    from rich.markup import escape

    defenders = sorted({d for d, _ in changed})
    attackers = sorted({a for _, a in changed})
    shown = (f"{', '.join(defenders)} (defenders)" if len(defenders) <= len(attackers)
             else f"{', '.join(attackers)} (attackers)")
    return (f"[yellow]note[/yellow]: {len(changed)} pairing(s) of run {escape(repr(run))}, "
            f"of {escape(shown)}, were stored from other code or settings than would play "
            "them now (a strategy's code, the tool's code or an arena changed); the run "
            "keeps them as they were: give --name NEW for a run that plays them again (the "
            "unchanged matches are reused)")


def partial_run_note(run: Run, doing: str) -> None:
    """Say on stderr (stdout may be the data) that ``run`` holds only some of its matches,
    and that the command is ``doing`` what it holds."""
    if not run.finished:
        sys.stderr.write(f"run {run.name!r} holds {run.stored} of its {run.total} matches "
                         f"({run.state}): {doing}\n")


def print_summary(console: Console, data: dict[str, Any], *, arenas: bool) -> None:
    # here, not at the top: --help stays fast
    from tournament.output.render import (
        leaderboard_tables,
        metagame_tables,
        pair_tables,
        planning_table,
    )

    pairs = data["pairs"] if arenas else {"overall": data["pairs"]["overall"]}
    for table in pair_tables(pairs):
        console.print(table)
    for table in leaderboard_tables(data["leaderboards"]):
        console.print(table)
    for table in metagame_tables(data.get("metagame")):
        console.print(table)
    console.print(planning_table(data["planning"]))
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(data["statuses"].items()))
    console.print(f"{data['matches']} matches: {statuses}")


def progress_console() -> Console:
    """Where a command's progress goes: standard error, so that its standard output holds
    its results alone."""
    # here, not at the top: --help stays fast
    from rich.console import Console

    return Console(stderr=True, emoji=False)


class Steps:
    """Progress of a command that takes more than a moment: a Rich progress bar in a
    terminal, plain lines (at most every ``every`` seconds, and at the end) elsewhere."""

    def __init__(self, console: Console, description: str, total: int | None = None, *,
                 every: float = 5.0) -> None:
        self.console, self.description, self.total, self.every = (console, description, total,
                                                                  every)
        self.done, self.text = 0, ""
        self.said: tuple[int, ...] = ()
        """What the last plain line counted (done, faults, errors)."""
        self.ended = {"fault": 0, "error": 0}
        self.live = console.is_terminal or bool(os.environ.get("TOURNAMENT_PROGRESS"))
        self.started = self.last = time.monotonic()
        self.bar: Progress | None = None

    def __enter__(self) -> Steps:
        if self.live:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                SpinnerColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            # what is under way names matches and tests ("drone[0.5]", "[/api/state]"):
            # shown as text, never read as markup
            self.bar = Progress(SpinnerColumn(), TextColumn("{task.description}",
                                                            style="bold", markup=False),
                                BarColumn(), MofNCompleteColumn(),
                                TextColumn("{task.fields[text]}", markup=False),
                                TimeElapsedColumn(),
                                TimeRemainingColumn(), console=self.console, transient=False)
            self.bar.__enter__()
            self.task = self.bar.add_task(self.description, total=self.total, text="")
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)
        elif exc[0] is None:
            self._line(final=True)

    def start(self, total: int, done: int = 0) -> None:
        """Set how much there is to do, and how much is done already."""
        self.total, self.done = total, done
        if self.bar is not None:
            self.bar.update(self.task, total=total, completed=done)

    def advance(self, n: int = 1, text: str | None = None, *, status: str | None = None) -> None:
        """``n`` more done (a match of ``status``: strategies' faults and the tool's errors
        are counted apart); ``text`` says what is under way."""
        self.done += n
        if status is not None and (kind := status_kind(status)) != "normal":
            self.ended[kind] += 1
        if text is not None:
            self.text = text
        shown = self.text + "".join(f"  {k}s {v}" for k, v in self.ended.items() if v)
        if self.bar is not None:
            self.bar.update(self.task, advance=n, text=shown)
        elif time.monotonic() - self.last >= self.every:
            self._line()

    def _line(self, final: bool = False) -> None:
        self.last = time.monotonic()
        count = f"{self.done}/{self.total}" if self.total else f"{self.done}"
        extra = f" {self.text}" if self.text and not final else ""
        ended = "".join(f", {k}s {v}" for k, v in self.ended.items() if v)
        counted = (self.done, *self.ended.values())
        if final and counted == self.said:  # the last tick said it all already
            return
        self.said = counted
        self.console.print(f"{self.description}: {count}{extra}{ended} "
                           f"({self.last - self.started:.0f} s)", highlight=False, markup=False)
