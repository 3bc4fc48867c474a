"""``tournament run``: a tournament into the database, then its tables."""

from __future__ import annotations

import argparse
import os
import sys

from tournament.choices import (
    CAPTURE_RULES,
    DEFAULT_ARENAS,
    DEFAULT_ATTACKERS,
    DEFAULT_DEFENDERS,
    DEFAULT_SEEDS,
)
from tournament.cli.common import (
    SEED_HELP,
    Steps,
    bounded_int,
    budget_argument,
    changed_note,
    db_argument,
    isolation_arguments,
    json_text,
    print_summary,
    progress_console,
    same_variant,
    seconds,
    standing_run,
    tournament_seed,
)
from tournament.errors import EntryError, SpecError
from tournament.game.team import Team
from tournament.limits import MAX_SEEDS, MAX_STEPS

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any

    from rich.console import Console

    from tournament.runs.config import TournamentConfig
    from tournament.runs.runner import RunResult
    from tournament.runs.store import Store

# The handlers import the rest themselves: that keeps the command's start-up fast.


def register(sub: Any) -> None:
    """Add the commands of this module to the subcommand parser."""
    run = sub.add_parser(
        "run", help="run a tournament (the default one with no arguments)",
        description="Play every defender variant against every attacker variant on every "
                    "arena over many seeds, store each match in SQLite, and report. A match "
                    "the database holds already (in any run, with the same identity: arena, "
                    "variants and their code, rules, engine, seed, limits) is reused, not "
                    "played again.",
        epilog=default_tournament_text() + " Enter a strategy against them with: tournament "
               "run --add-defenders SPEC (or --add-attackers, --add-arenas): a new run of the "
               "latest finished run that no league played (or --base RUN) with the additions, "
               "playing only their matches.",
    )
    run.add_argument("config", nargs="?", help="tournament .toml file (default: built-ins)")
    run.add_argument("--defenders", nargs="+", metavar="SPEC", help="defender variants")
    run.add_argument("--attackers", nargs="+", metavar="SPEC", help="attacker variants")
    run.add_argument("--arenas", nargs="+", metavar="ARENA", help="arena names or .toml paths")
    run.add_argument("--seeds", type=bounded_int(1, MAX_SEEDS),
                     help="matches per pairing and arena")
    run.add_argument("--seed", type=tournament_seed, help=SEED_HELP)
    run.add_argument("--max-steps", type=bounded_int(1, MAX_STEPS),
                     help="override every arena's max_steps")
    run.add_argument("--time-limit", type=seconds, default=argparse.SUPPRESS,  # given or not
                     help="seconds per strategy step, or none")
    budget_argument(run, argparse.SUPPRESS)
    run.add_argument("--capture", choices=CAPTURE_RULES,
                     help="capture rule of every match: sector (the thesis) or adjacent (a "
                          "defender also takes an attacker in a neighbouring sector)")
    run.add_argument("--engine", help="simple or cornell[:latency=1,...] for every match "
                                      "(default: each arena's own)")
    isolation_arguments(run, default=None)
    run.add_argument("--jobs", type=bounded_int(1, 1024), default=os.cpu_count() or 1,
                     help="worker processes (default: the number of cores; 1: one match at a time, "
                          "still in a worker process of its own)")
    run.add_argument("--dask", metavar="ADDRESS",
                     help="run on Dask: 'local' for a LocalCluster, or tcp://HOST:PORT")
    run.add_argument("--name", type=_run_name,
                     help="the run's name (default: from the configuration)")
    run.add_argument("--resume", metavar="RUN", help="finish a stored run as it was configured")
    addition_arguments(run)
    db_argument(run)
    run.add_argument("--json", action="store_true", help="print the run and its summary as JSON")
    run.set_defaults(run=cmd_run)


def missing_protections(config: TournamentConfig) -> tuple[str, ...]:
    """The sandbox's missing protections, where some strategy of ``config`` plays isolated."""
    # here, not at the top: --help stays fast
    from tournament.play.sandbox import protections
    from tournament.plugins.manager import shared_strategy_registry

    if config.isolation == "none" or not protections().missing:
        return ()
    registry = shared_strategy_registry()
    for team, specs in ((Team.DEFENDER, config.defenders), (Team.ATTACKER, config.attackers)):
        for spec in specs:
            if registry.recipe(spec, team).isolated(config.isolation):
                return protections().missing
    return ()


def default_tournament_text() -> str:
    """The default tournament, in words (from the code that defines it)."""
    return (f"The default tournament: defenders {', '.join(DEFAULT_DEFENDERS)}; attackers "
            f"{', '.join(DEFAULT_ATTACKERS)}; arenas {', '.join(DEFAULT_ARENAS)}; "
            f"{DEFAULT_SEEDS} seeds.")


def addition_arguments(parser: argparse.ArgumentParser) -> None:
    """``--add-defenders``, ``--add-attackers``, ``--add-arenas`` and ``--base``."""
    parser.add_argument("--add-defenders", nargs="+", metavar="SPEC", default=[],
                        help="defender variants to enter into the base run's tournament")
    parser.add_argument("--add-attackers", nargs="+", metavar="SPEC", default=[],
                        help="attacker variants to enter into it")
    parser.add_argument("--add-arenas", nargs="+", metavar="ARENA", default=[],
                        help="arenas to add to it")
    parser.add_argument("--base", metavar="RUN",
                        help="the stored run the additions are made to (default: the latest "
                             "finished run in the database that no league played, or the "
                             "default tournament in a new one)")


def _additions(args: argparse.Namespace) -> dict[str, list[str]]:
    return {key: getattr(args, f"add_{key}") for key in ("defenders", "attackers", "arenas")
            if getattr(args, f"add_{key}")}


def _base_config(args: argparse.Namespace) -> TournamentConfig:
    """The configuration additions are made to: ``--base`` (or the latest run) of the
    database, or the default tournament where it holds none."""
    # here, not at the top: --help stays fast
    from pathlib import Path

    from tournament.runs.config import TournamentConfig
    from tournament.runs.store import Store

    args.based_on = "the default tournament (the database holds no run yet)"
    if args.base is None and not Path(args.db).exists():
        args.based_on = (f"the default tournament (no database {str(args.db)!r} here yet: "
                         "--db names another)")
        return TournamentConfig()
    with Store(args.db, readonly=True) as store:
        runs = store.runs()
        if args.base is None and not runs:
            return TournamentConfig()
        run = store.run(args.base) if args.base is not None else standing_run(runs)
    if run is None:
        args.based_on = ("the default tournament (leagues played every run of the database: "
                         "--base RUN names one)")
        return TournamentConfig()
    config = TournamentConfig.from_dict(run.config, name=run.name)
    _base_strategies_known(config, run.name, args.base is None)
    args.base_holds = {key: set(getattr(config, key)) for key in ("defenders", "attackers",
                                                                  "arenas")}
    args.based_on = (f"run {run.name!r}" if args.base is not None else
                     f"the latest {'finished ' if run.finished else ''}run, {run.name!r} "
                     "(--base RUN names another)")
    return config



def _base_strategies_known(config: TournamentConfig, run: str, latest: bool) -> None:
    """Refuse a base run whose strategies are not all registered here, naming the run: the
    additions build on it, and a plugin it played may not be loaded now."""
    # here, not at the top: --help stays fast
    from tournament.plugins.manager import shared_strategy_registry
    from tournament.variant import parse_variant

    strategies = shared_strategy_registry()
    missing = {key: [spec for spec in getattr(config, key)
                     if parse_variant(spec).name not in strategies]
               for key in ("defenders", "attackers")}
    if not any(missing.values()):
        return
    which = f"the latest run, {run!r}" if latest else f"run {run!r}"
    one = sum(map(len, missing.values())) == 1
    names = "; ".join(f"{key}: {', '.join(repr(m) for m in specs)}"
                      for key, specs in missing.items() if specs)
    raise SpecError(f"{names} {'is' if one else 'are'} not registered here, and {which}, "
                    f"which the additions build on, plays {'it' if one else 'them'}: load the "
                    f"plugin that registers {'it' if one else 'them'} (TOURNAMENT_PLUGINS, or "
                    "install it), or give --base RUN (tournament runs lists them)")


def with_additions(config: TournamentConfig, additions: dict[str, list[str]],
                   name: str | None) -> TournamentConfig:
    """``config`` with more defenders, attackers or arenas: a new run's, named ``name`` (or
    by its digest). One it holds already is no addition: entering a strategy twice plays
    nothing the second time, and where nothing is new the run is ``config``'s own."""
    # here, not at the top: --help stays fast
    import dataclasses

    from tournament.variant import parse_variant

    changes: dict[str, Any] = {}
    for key, added in additions.items():
        added = [parse_variant(v).label for v in added] if key != "arenas" else list(added)
        present = getattr(config, key)
        same = same_variant(Team(key.removesuffix("s"))) if key != "arenas" else str
        held, new = {same(v) for v in present}, []
        for spec in added:  # one it holds, or one added already under another spelling: none
            if (variant := same(spec)) not in held:
                held.add(variant)
                new.append(spec)
        if new:
            changes[key] = (*present, *new)
    if not changes and name is None:
        return config
    return dataclasses.replace(config, name=name, **changes)


def _run_name(text: str) -> str:
    # here, not at the top: --help stays fast
    from tournament.runs.config import run_name_fault

    if fault := run_name_fault(text):
        raise argparse.ArgumentTypeError(f"{text[:40]!r}{'...' if len(text) > 40 else ''} "
                                         f"{fault}")
    return text


def _config_from_args(args: argparse.Namespace) -> TournamentConfig:
    # here, not at the top: --help stays fast
    import dataclasses

    from tournament.runs.config import TournamentConfig, load_config
    from tournament.variant import parse_variant

    additions = _additions(args)
    if args.base is not None and not additions:
        raise SpecError("--base names the run that --add-defenders, --add-attackers or "
                        "--add-arenas add to: give one of them")
    configured = args.config or args.defenders or args.attackers or args.arenas
    if additions and args.base is not None and configured:
        raise SpecError("--base takes its configuration from the stored run: give no "
                        "configuration file, --defenders, --attackers or --arenas with it")
    if additions and not configured:
        config = _base_config(args)
    else:
        config = load_config(args.config) if args.config else TournamentConfig()
    changes: dict[str, Any] = {}
    for key in ("defenders", "attackers", "arenas"):
        value = getattr(args, key)
        if value:
            if key != "arenas":
                value = [parse_variant(v).label for v in value]
            changes[key] = tuple(value)
    for key in ("seeds", "seed", "max_steps"):
        if getattr(args, key) is not None:
            changes[key] = getattr(args, key)
    for key in ("time_limit", "match_budget"):  # given, if only as none (no limit)
        if key in vars(args):
            changes[key] = vars(args)[key]
    if args.isolation is not None:
        changes["isolation"] = args.isolation
    if args.memory_limit is not None:
        changes["memory_limit"] = args.memory_limit
    if args.capture:
        changes["rules"] = {**config.rules, "capture": args.capture}
    if args.engine:
        # here, not at the top: --help stays fast
        from tournament.game.engine_options import engine_from_spec

        kind, params = engine_from_spec(args.engine)
        changes["engine"] = {"kind": kind, **params}
    if args.name:
        changes["name"] = args.name
    elif changes and not args.config:
        changes["name"] = None
    config = dataclasses.replace(config, **changes) if changes else config
    if additions:
        added = with_additions(config, additions, args.name)
        if added is config:  # nothing new: the run itself, so long as it is finished
            _held_already(args, config, additions)
        config = added
    return config


def _held_already(args: argparse.Namespace, config: TournamentConfig,
                  additions: dict[str, list[str]]) -> None:
    """Refuse additions its run holds already where that run is unfinished: playing it on
    is ``--resume``'s to do (a league's run would be played in full)."""
    # here, not at the top: --help stays fast
    from pathlib import Path

    from tournament.runs.store import Store

    if not Path(args.db).exists():
        return
    with Store(args.db, readonly=True) as store:
        run = store.find_run(config.run_name)
    if run is not None and not run.finished:
        what = ", ".join(f"--add-{key} {' '.join(values)}" for key, values in additions.items())
        raise SpecError(f"{what}: run {run.name!r} holds these already and is unfinished "
                        f"({run.stored} of {run.total} matches stored); tournament run "
                        f"--resume {run.name} plays the rest")


_CONFIGURING = ("config", "defenders", "attackers", "arenas", "seeds", "seed", "max_steps",
                "time_limit", "match_budget", "capture", "engine", "isolation", "memory_limit",
                "name", "base")
"""What ``run`` reads into a run's configuration: none of it may come with ``--resume``."""


def _check_resume(args: argparse.Namespace) -> None:
    """Refuse anything that would configure a run given with ``--resume`` (it finishes the
    run as it was configured: the option would be ignored)."""
    values = vars(args)
    given = [key for key in _CONFIGURING  # the limits are absent unless given (none: None)
             if (key in values if key in ("time_limit", "match_budget")
                 else values.get(key) is not None)]
    given += [f"add_{key}" for key in _additions(args)]
    if given:
        named = ", ".join("the configuration file" if k == "config" else
                          "--" + k.replace("_", "-") for k in given)
        raise SpecError(f"--resume {args.resume}: finishes the run as it was configured, so "
                        f"{named} would change nothing; give none of it (a changed run is a "
                        "new run: give it without --resume)")


def cmd_run(args: argparse.Namespace, console: Console) -> int:
    """``tournament run``: play a tournament into the database, then report."""
    # here, not at the top: --help stays fast
    from rich.markup import escape

    from tournament.play.sandbox import level_of
    from tournament.play.seats import stopped_by
    from tournament.runs.store import Store
    from tournament.runs.summary_cache import run_summary

    config = _checked_config(args)
    status_console = progress_console()  # progress and notes: stdout holds the tables alone
    if missing := missing_protections(config):
        status_console.print(f"[yellow]sandbox[/yellow]: isolated strategies play at level "
                             f"{escape(level_of(config.isolation))} here; missing: "
                             f"{escape('; '.join(missing))}", highlight=False)
    if based_on := getattr(args, "based_on", None):
        status_console.print(_addition_note(args, based_on), highlight=False, soft_wrap=True)
    if note := _defaults_note(args, config):
        status_console.print(note, highlight=False, soft_wrap=True)
    with Store(args.db) as store:
        try:
            result = _play(args, store, config, status_console)
        except KeyboardInterrupt:
            word, code = stopped_by()
            status_console.print(f"[yellow]{word}[/yellow]: every finished match is stored; "
                                 "run the same command again to resume")
            return code
        data = run_summary(store, result.run.id)
    if result.changed:
        status_console.print(changed_note(result.run.name, result.changed), highlight=False,
                             soft_wrap=True)
    if args.json:
        out = {"run": result.run.to_dict(), "played": result.played, "skipped": result.skipped,
               "reused": result.reused, "faults": result.faults, "errors": result.errors,
               "changed_pairings": [list(p) for p in result.changed], "wall_s": result.wall_s,
               "summary": data}
        sys.stdout.write(json_text(out) + "\n")
        return 0
    console.print(f"run [bold]{escape(result.run.name)}[/bold] (id {result.run.id}) in "
                  f"{escape(str(args.db))}: played {result.played}, reused {result.reused} from "
                  f"other runs, already stored {result.skipped - result.reused}, faults "
                  f"{result.faults}, errors {result.errors}, {result.wall_s:.1f} s",
                  soft_wrap=True)
    print_summary(console, data, arenas=False)
    return 0


def _defaults_note(args: argparse.Namespace, config: Any) -> str | None:
    """What a tournament file leaves to the default tournament (its defenders, attackers or
    arenas), said: a file sets only what it names."""
    if not args.config or args.resume:
        return None
    # here, not at the top: --help stays fast
    from rich.markup import escape

    from tournament.files import load_toml

    data = load_toml(args.config, "tournament")
    left = [key for key in ("defenders", "attackers", "arenas")
            if key not in data and not getattr(args, key, None)]
    if not left:
        return None
    return (f"[yellow]note[/yellow]: {escape(str(args.config))} names no {' or '.join(left)}: "
            + "; ".join(f"the default {key} play ({escape(', '.join(getattr(config, key)))})"
                        for key in left))


def _addition_note(args: argparse.Namespace, based_on: str) -> str:
    """What ``run --add-*`` adds, and to which run; what the run holds already, so said."""
    # here, not at the top: --help stays fast
    from rich.markup import escape

    from tournament.variant import parse_variant

    held = getattr(args, "base_holds", {})
    new, old = [], []
    for key, values in _additions(args).items():
        label = (lambda v: v) if key == "arenas" else (lambda v: parse_variant(v).label)
        fresh = [v for v in values if label(v) not in held.get(key, set())]
        new += [f"{key} {', '.join(fresh)}"] if fresh else []
        old += [f"{key} {', '.join(v for v in values if v not in fresh)}"] if len(
            fresh) < len(values) else []
    if new:
        text = f"adding {escape('; '.join(new))} to {escape(based_on)}"
    elif args.name:  # a new run of the base's configuration: what changed since plays again
        text = (f"run {escape(repr(args.name))}: the configuration of {escape(based_on)} again, "
                "its stored matches reused where nothing that plays them changed")
    else:
        text = f"nothing new for {escape(based_on)}"
    if old:
        text += (f" ({escape('; '.join(old))}: held there already, played where missing or "
                 "stored from other code)")
    return text


def _checked_config(args: argparse.Namespace) -> TournamentConfig:
    """The run's configuration, checked before the database is opened (a bad one leaves no
    file); from here on no sandbox sees the results database."""
    # here, not at the top: --help stays fast
    from tournament.play.sandbox import hide
    from tournament.runs.runner import check_config
    from tournament.runs.store import Store

    if args.resume:
        _check_resume(args)
    if args.dask is not None:  # refused before the database is made
        from tournament.runs.runner import require_dask

        require_dask()
    config = _config_from_args(args)
    config.check_size("the command line" if not args.config else args.config)
    hide(args.db)  # no sandbox started from here on sees the results database
    if args.resume:  # a run to finish is in a database that exists
        Store(args.db, readonly=True).close()
    else:  # before the database is made: a bad configuration leaves no file
        try:
            check_config(config)
        except EntryError as exc:
            added = [v.partition(":")[0] for v in _additions(args).get(exc.key, [])]
            names = [v.partition(":")[0] for v in getattr(config, exc.key)]
            # the addition's fault, unless an entry of the base bears the same name
            if any(f"'{n}'" in exc.fault and names.count(n) == added.count(n) for n in added):
                raise SpecError(f"--add-{exc.key}: {exc.fault}") from None
            if args.config and not getattr(args, exc.key):  # the entry is the file's
                raise SpecError(f"{args.config}: {exc}") from None
            raise
    return config


def _play(args: argparse.Namespace, store: Store, config: TournamentConfig,
          status_console: Console) -> RunResult:
    """The tournament played into ``store``, its progress shown on ``status_console``."""
    # here, not at the top: --help stays fast
    from tournament.runs.runner import run_tournament

    steps = Steps(status_console, "matches")

    def on_start(total: int, stored: int) -> None:
        steps.start(total, stored)
        if stored:
            status_console.print(f"{stored} of {total} matches need not be played: stored in "
                                 "this run already, or reused from another run by identity")

    def on_match(task: dict[str, Any], row: dict[str, Any]) -> None:
        steps.advance(status=row["status"])

    with steps:
        return run_tournament(store, config, jobs=args.jobs, dask=args.dask,
                              resume=args.resume, on_start=on_start, on_match=on_match,
                              checked=not args.resume)
