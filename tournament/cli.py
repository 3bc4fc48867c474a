"""The ``tournament`` command."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sqlite3
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    TextColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text

from tournament import __version__
from tournament.config import TournamentConfig, load_config
from tournament.engine import DEFAULT_TIME_LIMIT
from tournament.errors import SpecError, TournamentError
from tournament.limits import MAX_SEED, MAX_SEEDS, MAX_STEPS, MAX_TIME_LIMIT
from tournament.plugins import (
    arena_registry,
    plugin_distributions,
    predictor_registry,
    strategy_registry,
)
from tournament.record import MatchRecord, load_record, record_from_data
from tournament.render import (
    board,
    leaderboard_tables,
    pair_tables,
    planning_table,
    summary_table,
)
from tournament.seats import DEFAULT_MEMORY_LIMIT, ISOLATIONS, Recipe, StrategyFailed, probe
from tournament.store import Store, store_error
from tournament.strategy import Team
from tournament.summary import summary
from tournament.variant import parse_variant

DEFAULT_ARENA = "thesis-300"
DEFAULT_DEFENDER = "assign"
DEFAULT_ATTACKER = "scripted"


def _bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: a whole number from ``low`` to ``high``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value} is not from {low} to {high}")
        return value

    return parse


_non_negative_int = _bounded_int(0, MAX_SEED)
_positive_int = _bounded_int(1, MAX_SEED)


def _seconds(text: str) -> float | None:
    if text.lower() in ("none", "off", "0"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not 0 < value <= MAX_TIME_LIMIT:
        raise argparse.ArgumentTypeError(f"{text} is not a number of seconds from 0 to "
                                         f"{MAX_TIME_LIMIT:g} (or none)")
    return value


DEFAULT_DB = "tournament.sqlite"


def _db_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--db", default=os.environ.get("TOURNAMENT_DB", DEFAULT_DB),
                        help=f"SQLite results database (default {DEFAULT_DB}, or "
                             "$TOURNAMENT_DB)")


def _isolation_arguments(parser: argparse.ArgumentParser, default: str | None = "auto") -> None:
    parser.add_argument(
        "--isolation", choices=ISOLATIONS, default=default,
        help="where strategies play: auto (built-ins in the engine's process, plugins each in "
             "a process of their own), none, or process (default auto)")
    parser.add_argument("--memory-limit", type=_bounded_int(64, 1 << 20), default=None,
                        metavar="MIB",
                        help="memory an isolated strategy may allocate "
                             f"(default {DEFAULT_MEMORY_LIMIT} MiB)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog="tournament",
        description="RoboFlag strategy tournaments: LP path planning with adversaries.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    play = sub.add_parser("play", help="play one match and show it",
                          description="Play one match between a defender and an attacker.")
    play.add_argument("arena", nargs="?", default=DEFAULT_ARENA,
                      help=f"arena name or path to an arena .toml (default {DEFAULT_ARENA})")
    play.add_argument("defender", nargs="?", default=DEFAULT_DEFENDER,
                      help=f"defender spec NAME[:key=value,...] (default {DEFAULT_DEFENDER})")
    play.add_argument("attacker", nargs="?", default=DEFAULT_ATTACKER,
                      help=f"attacker spec NAME[:key=value,...] (default {DEFAULT_ATTACKER})")
    play.add_argument("--seed", type=_non_negative_int, default=0, help="match seed (default 0)")
    play.add_argument("--max-steps", type=_bounded_int(1, MAX_STEPS), default=None,
                      help="override the arena's max_steps")
    play.add_argument("--time-limit", type=_seconds, default=DEFAULT_TIME_LIMIT,
                      help=f"seconds per strategy step, or 'none' (default {DEFAULT_TIME_LIMIT})")
    play.add_argument("--engine", help="simple (default) or cornell[:latency=1,drop=0.1,...]")
    _isolation_arguments(play)
    play.add_argument("--json", action="store_true", help="print the match record as JSON")
    play.add_argument("--no-board", action="store_true", help="do not draw the board")
    play.set_defaults(run=cmd_play)

    arenas = sub.add_parser("arenas", help="list registered arenas",
                            description="List the registered arenas and their geometry.")
    arenas.add_argument("--json", action="store_true", help="print the arenas as JSON")
    arenas.set_defaults(run=cmd_arenas)

    strategies = sub.add_parser("strategies", help="list registered strategies",
                                description="List the registered strategies and parameters.")
    strategies.add_argument("--json", action="store_true", help="print the strategies as JSON")
    strategies.set_defaults(run=cmd_strategies)

    plan = sub.add_parser(
        "plan", help="solve one planning step from a given state",
        description="Run one step of a strategy (e.g. an LP planner) from a state file.",
    )
    plan.add_argument("arena", help="arena name or path to an arena .toml")
    plan.add_argument("strategy", help="strategy spec NAME[:key=value,...]")
    plan.add_argument("--state", required=True,
                      help='STATE.json: {"defenders": [ids], "attackers": [ids], '
                           '"defenders_prev": [ids], "attackers_prev": [ids]} (*_prev optional)')
    plan.add_argument("--team", choices=[t.value for t in Team],
                      help="the side the strategy plays (default: its first)")
    plan.add_argument("--time-limit", type=_seconds, default=DEFAULT_TIME_LIMIT,
                      help=f"seconds the step may take, or none (default {DEFAULT_TIME_LIMIT})")
    _isolation_arguments(plan)
    plan.add_argument("--json", action="store_true", help="print the result as JSON")
    plan.set_defaults(run=cmd_plan)

    run = sub.add_parser(
        "run", help="run a tournament (the default one with no arguments)",
        description="Play every defender variant against every attacker variant on every "
                    "arena over many seeds, store each match in SQLite, and report.",
    )
    run.add_argument("config", nargs="?", help="tournament .toml file (default: built-ins)")
    run.add_argument("--defenders", nargs="+", metavar="SPEC", help="defender variants")
    run.add_argument("--attackers", nargs="+", metavar="SPEC", help="attacker variants")
    run.add_argument("--arenas", nargs="+", metavar="ARENA", help="arena names or .toml paths")
    run.add_argument("--seeds", type=_bounded_int(1, MAX_SEEDS),
                     help="matches per pairing and arena")
    run.add_argument("--seed", type=_non_negative_int, help="the tournament seed")
    run.add_argument("--max-steps", type=_bounded_int(1, MAX_STEPS),
                     help="override every arena's max_steps")
    run.add_argument("--time-limit", type=_seconds, help="seconds per strategy step, or none")
    run.add_argument("--engine", help="simple or cornell[:latency=1,...] for every match "
                                      "(default: each arena's own)")
    _isolation_arguments(run, default=None)
    run.add_argument("--jobs", type=_bounded_int(1, 1024), default=os.cpu_count() or 1,
                     help="worker processes (default: the number of cores; 1 = serial)")
    run.add_argument("--dask", metavar="ADDRESS",
                     help="run on Dask: 'local' for a LocalCluster, or tcp://HOST:PORT")
    run.add_argument("--name", help="the run's name (default: from the configuration)")
    run.add_argument("--resume", metavar="RUN", help="finish a stored run as it was configured")
    _db_argument(run)
    run.add_argument("--json", action="store_true", help="print the run and its summary as JSON")
    run.set_defaults(run=cmd_run)

    runs = sub.add_parser("runs", help="list the runs in a database",
                          description="List the runs stored in a results database.")
    _db_argument(runs)
    runs.add_argument("--json", action="store_true", help="print the runs as JSON")
    runs.set_defaults(run=cmd_runs)

    show = sub.add_parser("show", help="show a run's tables",
                          description="Pair tables, leaderboards and planning times of a run.")
    show.add_argument("run_name", nargs="?", metavar="RUN", help="run name or id (default: latest)")
    _db_argument(show)
    show.add_argument("--json", action="store_true", help="print the summary as JSON")
    show.set_defaults(run=cmd_show)

    export = sub.add_parser("export", help="export a run's matches",
                            description="Export every stored match of a run as CSV or JSON.")
    export.add_argument("run_name", metavar="RUN", help="run name or id")
    export.add_argument("--format", choices=["csv", "json"], default="csv")
    export.add_argument("--out", help="file to write (default: standard output)")
    _db_argument(export)
    export.set_defaults(run=cmd_export)

    report = sub.add_parser("report", help="write a run's report (Markdown and HTML)",
                            description="Write DIR/report.md and a self-contained "
                                        "DIR/index.html with tables and figures of a run.")
    report.add_argument("run_name", nargs="?", metavar="RUN",
                        help="run name or id (default: latest)")
    report.add_argument("--out", help="directory (default reports/RUN)")
    _db_argument(report)
    report.set_defaults(run=cmd_report)

    reproduce = sub.add_parser(
        "reproduce", help="reproduce the thesis's chapter 5",
        description="Play the six experiments of the thesis's chapter 5 and write "
                    "reports/thesis/report.md and index.html: thesis beside measurement.")
    reproduce.add_argument("--seeds", type=_bounded_int(1, MAX_SEEDS), default=20,
                           help="matches per experiment (default 20)")
    reproduce.add_argument("--jobs", type=_bounded_int(1, 1024), default=os.cpu_count() or 1,
                           help="worker processes (default: the number of cores)")
    reproduce.add_argument("--out", default="reports/thesis", help="directory of the report")
    _db_argument(reproduce)
    reproduce.set_defaults(run=cmd_reproduce)

    bench = sub.add_parser(
        "bench", help="run the benchmarks and write their report",
        description="Run the benchmark suites of benchmarks/ and the scaling runs, and write "
                    "reports/benchmarks/report.md and index.html (from the source checkout).")
    bench.add_argument("--quick", action="store_true", help="fewer sizes and rounds")
    bench.add_argument("--out", default="reports/benchmarks", help="directory of the report")
    bench.set_defaults(run=cmd_bench)

    replay = sub.add_parser("replay", help="play a stored match back",
                            description="Play a stored match back step by step in the "
                                        "terminal, or write it as an animated GIF.")
    replay.add_argument("match", nargs="?", type=_positive_int,
                        help="match id (tournament export lists them)")
    replay.add_argument("--record", help="a match record JSON file (tournament play --json)")
    replay.add_argument("--arena", help="arena name or file, if the record's is not registered")
    replay.add_argument("--gif", help="write an animation to this file instead")
    replay.add_argument("--delay", type=float, default=0.25, help="seconds per step (terminal)")
    _db_argument(replay)
    replay.set_defaults(run=cmd_replay)

    predictors = sub.add_parser("predictors", help="list registered enemy predictors",
                                description="List the registered enemy predictors (G matrices).")
    predictors.add_argument("--json", action="store_true", help="print the predictors as JSON")
    predictors.set_defaults(run=cmd_predictors)

    predict = sub.add_parser(
        "predict", help="predict enemy occupancy and draw it",
        description="Predict where enemy units will be over the horizon and draw a heat map.",
    )
    predict.add_argument("arena", help="arena name or path to an arena .toml")
    predict.add_argument("predictor", help="predictor spec NAME[:key=value,...]")
    predict.add_argument("--positions", required=True,
                         help="enemy sectors now: ids or row:col, comma-separated")
    predict.add_argument("--prev", help="enemy sectors one step earlier (velocity predictors)")
    predict.add_argument("--own", help="the predicting team's sectors (g-attack)")
    predict.add_argument("--team", choices=[t.value for t in Team],
                         help="the team predicted (default: the predictor's first)")
    predict.add_argument("--horizon", type=_bounded_int(1, 500), default=6,
                         help="stages to predict, N_p (default 6)")
    predict.add_argument("--out", help="PNG file for the heat map "
                                       "(default reports/predictions/ARENA-PREDICTOR.png)")
    predict.add_argument("--json", action="store_true", help="print the summary as JSON")
    predict.set_defaults(run=cmd_predict)
    return parser


def _recipes(args: argparse.Namespace, arena: Any, *teams: tuple[str, Team]) -> list[Recipe]:
    """The strategies of a command, each checked where it will play, on its arena."""
    strategies = strategy_registry()
    max_steps = getattr(args, "max_steps", None) or arena.max_steps
    out = []
    for spec, team in teams:
        recipe = strategies.recipe(spec, team)
        fault = probe(recipe, args.isolation, [(arena, max_steps)])
        if fault:
            raise SpecError(fault)
        out.append(recipe)
    return out


def cmd_play(args: argparse.Namespace, console: Console) -> int:
    """``tournament play``: one match, played in a worker process so that nothing a strategy
    does can end the command."""
    from tournament.cornell import engine_from_spec
    from tournament.runner import play_contained

    arena = arena_registry().resolve(args.arena)
    engine_from_spec(args.engine)
    defender, attacker = _recipes(args, arena, (args.defender, Team.DEFENDER),
                                  (args.attacker, Team.ATTACKER))
    task = {"arena": args.arena, "defender": defender.label, "attacker": attacker.label,
            "seed_index": 0, "seed": args.seed, "time_limit": args.time_limit,
            "max_steps": args.max_steps, "rules": {}, "engine": args.engine,
            "isolation": args.isolation,
            "memory_limit": args.memory_limit or DEFAULT_MEMORY_LIMIT}
    row = play_contained(task)
    if row["record"] is None:
        if args.json:
            sys.stdout.write(json.dumps(row) + "\n")
        blame = f" ({row['at_fault']} at fault)" if row["at_fault"] else ""
        Console(stderr=True).print(f"[bold red]{row['status']}[/bold red]{blame}: "
                                   f"{escape(row['message'])}", highlight=False)
        return 1
    record = MatchRecord.from_dict(row["record"])
    if args.json:
        sys.stdout.write(record.to_json() + "\n")
    else:
        console.print(summary_table(record))
        if record.events:
            console.print()
            for e in record.events:
                who = f" by defender {e.defender}" if e.defender is not None else ""
                swap = " (swap)" if e.swap else ""
                console.print(f"  step {e.step:>3}: attacker {e.attacker} {e.kind}{who} "
                              f"at sector {e.sector}{swap}")
        if not args.no_board:
            console.print()
            console.print(board(arena, record))
    return 0 if record.status == "normal" else 1


def _param_text(params: list[dict[str, Any]]) -> str:
    return ", ".join(f"{p['name']}: {p['type']} = {p['default']!r}" for p in params)


def _list_classes(args: argparse.Namespace, console: Console, registry: Any, *, title: str,
                  sides: str) -> int:
    """List a registry of strategy or predictor classes, for people or as JSON."""
    dists = plugin_distributions()
    items = []
    for entry in registry:
        cls = entry.obj
        teams = cls.teams if isinstance(cls.teams, tuple) else None  # a property: its parts'
        items.append({
            "name": entry.name,
            sides: [t.value for t in teams] if teams is not None else None,
            "plugin": entry.plugin,
            "distribution": dists.get(entry.plugin),
            "description": cls.summary(),
            "class": f"{cls.__module__}.{cls.__qualname__}",
            "parameters": [p.to_dict() for p in cls.parameters()],
        })
    if args.json:
        sys.stdout.write(json.dumps(items, indent=2) + "\n")
        return 0
    table = Table(title=title)
    for col in ("name", sides, "plugin", "description", "parameters"):
        table.add_column(col, overflow="fold")
    for item in items:
        plugin = item["plugin"] + (f" ({item['distribution']})" if item["distribution"] else "")
        table.add_row(item["name"], ", ".join(item[sides]) if item[sides] else "as its parts",
                      plugin, escape(item["description"]),
                      escape(_param_text(item["parameters"])) or "-")
    console.print(table)
    return 0


def cmd_strategies(args: argparse.Namespace, console: Console) -> int:
    """``tournament strategies``: what is registered."""
    return _list_classes(args, console, strategy_registry(), title="Registered strategies",
                         sides="teams")


def cmd_plan(args: argparse.Namespace, console: Console) -> int:
    """``tournament plan``: one planning step from a state file."""
    from tournament.plan import load_state, plan_step

    arena = arena_registry().resolve(args.arena)
    cls = strategy_registry().get(parse_variant(args.strategy).name)
    team = Team(args.team) if args.team else cls.teams[0]
    (recipe,) = _recipes(args, arena, (args.strategy, team))
    state = load_state(args.state, arena)
    try:
        result = plan_step(arena, recipe, team, state, isolation=args.isolation,
                           time_limit=args.time_limit,
                           memory_limit=args.memory_limit or DEFAULT_MEMORY_LIMIT)
    except StrategyFailed as failure:
        Console(stderr=True).print(f"[bold red]{failure.status}[/bold red]: "
                                   f"{escape(str(failure))}", highlight=False)
        return 1
    if args.json:
        sys.stdout.write(json.dumps(result) + "\n")
        return 0
    own = state["defenders" if team is Team.DEFENDER else "attackers"]
    table = Table(title=f"{recipe.label} on {arena.name}: one {team.value} step")
    table.add_column("unit", justify="right")
    table.add_column("from")
    table.add_column("to")
    for i, (a, b) in enumerate(zip(own.tolist(), result["moves"], strict=True)):
        ra, ca = arena.coords(a)
        rb, cb = arena.coords(b)
        table.add_row(str(i), f"{a} [{ra}, {ca}]", f"{b} [{rb}, {cb}]" + (
            "" if a != b else " (stays)"))
    console.print(table)
    figures = Table(show_header=False, box=None)
    for key in ("objective", "status", "integral", "variables", "constraints"):
        if result[key] is not None:
            figures.add_row(key, str(result[key]))
    for key in ("build_s", "solve_s", "planning_s"):
        if result[key] is not None:
            figures.add_row(key.replace("_s", " time"), f"{1e3 * result[key]:.3f} ms")
    for key, value in result["figures"].items():
        figures.add_row(key, f"{1e3 * value:.3f} ms" if key.endswith("_s") else str(value))
    console.print(figures)
    return 0


def _config_from_args(args: argparse.Namespace) -> TournamentConfig:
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
    if args.time_limit is not None:
        changes["time_limit"] = args.time_limit
    if args.isolation is not None:
        changes["isolation"] = args.isolation
    if args.memory_limit is not None:
        changes["memory_limit"] = args.memory_limit
    if args.engine:
        from tournament.cornell import engine_from_spec

        kind, params = engine_from_spec(args.engine)
        changes["engine"] = {"kind": kind, **params}
    if args.name:
        changes["name"] = args.name
    elif changes and not args.config:
        changes["name"] = None
    return dataclasses.replace(config, **changes) if changes else config


class _RateColumn(ProgressColumn):
    """Matches per second, and errors so far."""

    def render(self, task: Any) -> Text:
        speed = task.finished_speed or task.speed
        rate = f"{speed:.1f}/s" if speed else "-/s"
        errors = task.fields.get("errors", 0)
        return Text(f"{rate}  errors {errors}", style="red" if errors else "")


def cmd_run(args: argparse.Namespace, console: Console) -> int:
    """``tournament run``: play a tournament into the database, then report."""
    from tournament.runner import run_tournament

    config = _config_from_args(args)
    config.check_size("the command line" if not args.config else args.config)
    if args.resume and (args.config or args.defenders or args.attackers or args.arenas):
        raise SpecError("--resume finishes a stored run as configured: give no configuration")
    status_console = Console(stderr=True) if args.json else console
    with Store(args.db) as store:
        progress = Progress(
            TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
            _RateColumn(), TimeRemainingColumn(), console=status_console,
            disable=not status_console.is_terminal and not os.environ.get("TOURNAMENT_PROGRESS"),
        )
        state: dict[str, Any] = {"errors": 0}

        def on_start(total: int, stored: int) -> None:
            state["task"] = progress.add_task("matches", total=total, completed=stored,
                                              errors=0)
            if stored:
                status_console.print(f"resuming: {stored} of {total} matches already stored")

        def on_match(task: dict[str, Any], row: dict[str, Any]) -> None:
            state["errors"] += row["status"] != "normal"
            progress.update(state["task"], advance=1, errors=state["errors"])

        try:
            with progress:
                result = run_tournament(store, config, jobs=args.jobs, dask=args.dask,
                                        resume=args.resume, on_start=on_start,
                                        on_match=on_match)
        except KeyboardInterrupt:
            status_console.print("[yellow]interrupted[/yellow]: every finished match is stored; "
                                 "run the same command again to resume")
            return 130
        matches = list(store.matches(result.run.id))
    data = summary(matches)
    if args.json:
        out = {"run": result.run.to_dict(), "played": result.played, "skipped": result.skipped,
               "errors": result.errors, "wall_s": result.wall_s, "summary": data}
        sys.stdout.write(json.dumps(out) + "\n")
        return 0
    console.print(f"run [bold]{escape(result.run.name)}[/bold] (id {result.run.id}) in "
                  f"{escape(str(args.db))}: played {result.played}, already stored "
                  f"{result.skipped}, errors {result.errors}, {result.wall_s:.1f} s")
    _print_summary(console, data, arenas=False)
    return 0


def _print_summary(console: Console, data: dict[str, Any], *, arenas: bool) -> None:
    pairs = data["pairs"] if arenas else {"overall": data["pairs"]["overall"]}
    for table in pair_tables(pairs):
        console.print(table)
    for table in leaderboard_tables(data["leaderboards"]):
        console.print(table)
    console.print(planning_table(data["planning"]))
    statuses = ", ".join(f"{k} {v}" for k, v in sorted(data["statuses"].items()))
    console.print(f"{data['matches']} matches: {statuses}")


def cmd_runs(args: argparse.Namespace, console: Console) -> int:
    """``tournament runs``: the runs in a database."""
    with Store(args.db, readonly=True) as store:
        runs = store.runs()
    if args.json:
        sys.stdout.write(json.dumps([r.to_dict() for r in runs]) + "\n")
        return 0
    table = Table(title=f"Runs in {escape(str(args.db))}")
    for col in ("id", "name", "matches", "started", "finished", "defenders x attackers x "
                "arenas x seeds"):
        table.add_column(col, overflow="fold")
    for r in runs:
        c = r.config
        shape = (f"{len(c['defenders'])} x {len(c['attackers'])} x {len(c['arenas'])} x "
                 f"{c['seeds']}")
        table.add_row(str(r.id), escape(r.name), f"{r.stored} / {r.total}", r.started,
                      r.finished or "[yellow]unfinished[/yellow]", shape)
    console.print(table)
    return 0


def cmd_show(args: argparse.Namespace, console: Console) -> int:
    """``tournament show``: a run's tables."""
    with Store(args.db, readonly=True) as store:
        run = store.run(args.run_name)
        data = summary(store.matches(run.id))
    if args.json:
        sys.stdout.write(json.dumps({"run": run.to_dict(), "summary": data}) + "\n")
        return 0
    console.print(f"run [bold]{escape(run.name)}[/bold] (id {run.id}): {run.stored} of "
                  f"{run.total} matches stored" + ("" if run.finished else ", unfinished"))
    _print_summary(console, data, arenas=True)
    return 0


EXPORT_FIELDS = ("id", "arena", "defender", "attacker", "seed_index", "seed", "status",
                 "end_reason", "at_fault", "message", "steps", "infiltrations",
                 "interceptions", "active", "wall_s", "finished")


def cmd_export(args: argparse.Namespace, console: Console) -> int:
    """``tournament export``: every match of a run, as CSV or JSON."""
    import csv
    import io

    with Store(args.db, readonly=True) as store:
        run = store.run(args.run_name)
        matches = list(store.matches(run.id, records=args.format == "json"))
    if args.format == "json":
        text = json.dumps({"run": run.to_dict(), "matches": matches})
    else:
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        outcome_keys = ["attacker_path_lengths", "defender_distance"]
        writer.writerow([*EXPORT_FIELDS, *outcome_keys, "defender_planning_mean_s",
                         "attacker_planning_mean_s"])
        for m in matches:
            o = m["outcome"]
            writer.writerow([m[k] for k in EXPORT_FIELDS]
                            + [";".join(f"{x:.3f}" for x in o.get(k, [])) for k in outcome_keys]
                            + [o.get("planning_mean_s", {}).get(t, "") for t in
                               ("defender", "attacker")])
        text = buffer.getvalue()
    if args.out:
        try:
            with open(args.out, "w", encoding="utf-8") as handle:
                handle.write(text if text.endswith("\n") else text + "\n")
        except OSError as exc:
            raise SpecError(f"--out {args.out}: cannot write: {exc}") from None
        console.print(f"wrote {len(matches)} matches to {escape(args.out)}")
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 0


def cmd_report(args: argparse.Namespace, console: Console) -> int:
    """``tournament report``: a run as Markdown and HTML."""


    from tournament.report import write_report

    with Store(args.db, readonly=True) as store:
        run = store.run(args.run_name)
        out = Path(args.out) if args.out else Path("reports") / run.name
        with console.status(f"writing the report of {run.name}"):
            md, page = write_report(store, run, out)
    console.print(f"wrote {escape(str(md))} and {escape(str(page))}")
    return 0


def cmd_reproduce(args: argparse.Namespace, console: Console) -> int:
    """``tournament reproduce``: chapter 5, thesis beside measurement."""


    from tournament.thesis import reproduce

    with Store(args.db) as store, console.status("reproducing chapter 5") as status:
        md, page = reproduce(store, Path(args.out), seeds=args.seeds, jobs=args.jobs,
                             on_progress=lambda text: status.update(f"playing {text}"))
    console.print(f"wrote {escape(str(md))} and {escape(str(page))}")
    return 0


def cmd_bench(args: argparse.Namespace, console: Console) -> int:
    """``tournament bench``: benchmarks and scaling, written up."""


    from tournament.bench import write_bench_report

    with console.status("benchmarking") as status:
        try:
            md, page = write_bench_report(Path(args.out), quick=args.quick,
                                          log=lambda text: status.update(f"benchmarking: {text}"))
        except RuntimeError as exc:
            raise TournamentError(str(exc)) from None
    console.print(f"wrote {escape(str(md))} and {escape(str(page))}")
    return 0


def _load_replay(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:


    if args.record:
        record = load_record(Path(args.record))
        data = record.to_dict()
    elif args.match is not None:
        with Store(args.db, readonly=True) as store:
            data = store.match_record(args.match)
        record = record_from_data(data, f"match {args.match}")
    else:
        raise SpecError("give a MATCH id or --record FILE")
    arena = arena_registry().resolve(args.arena or record.arena)
    if arena.digest != record.arena_digest:
        raise SpecError(f"arena {arena.name!r} is not the one the match was played on "
                        f"(digest {arena.digest}, record {record.arena_digest}); give --arena")
    for key in ("defender_positions", "attacker_positions"):
        if max((s for row in getattr(record, key) for s in row), default=0) >= arena.n_sectors:
            raise SpecError(f"{key}: sectors off the grid of arena {arena.name!r}")
    return arena, data


def cmd_replay(args: argparse.Namespace, console: Console) -> int:
    """``tournament replay``: a stored match, step by step."""
    import time

    from rich.live import Live

    arena, data = _load_replay(args)
    record = MatchRecord.from_dict(data)
    if args.gif:
        from tournament.plots import replay_gif

        with console.status("drawing frames"):
            path = replay_gif(arena, data, args.gif, fps=1.0 / max(args.delay, 0.01))
        console.print(f"wrote {escape(str(path))} ({record.steps + 1} frames)")
        return 0
    with Live(console=console, refresh_per_second=20) as live:
        for step in range(record.steps + 1):
            status = record.attacker_status(step)
            header = (f"{escape(record.defender)} vs {escape(record.attacker)} on "
                      f"{escape(record.arena)}, seed {record.seed}: step {step} of "
                      f"{record.steps}; attackers " + ", ".join(status))
            live.update(Text.assemble(header + "\n\n", board(arena, record, step)))
            time.sleep(max(args.delay, 0.0))
    console.print(summary_table(record))
    return 0


def cmd_predictors(args: argparse.Namespace, console: Console) -> int:
    """``tournament predictors``: what is registered."""
    return _list_classes(args, console, predictor_registry(),
                         title="Registered enemy predictors", sides="predicts")


def parse_sectors(text: str | None, arena: Any, option: str) -> np.ndarray | None:
    """Sectors from ``3,17,4:5`` (ids or row:col), checked against the arena."""
    if text is None:
        return None
    out = []
    for token in (t.strip() for t in text.split(",")):
        if not token:
            continue
        try:
            if ":" in token:
                row, col = (int(v) for v in token.split(":"))
                if not (0 <= row < arena.height and 0 <= col < arena.width):
                    raise SpecError(f"{option}: {token} is off the {arena.width} x "
                                    f"{arena.height} grid of {arena.name!r}")
                out.append(row * arena.width + col)
            else:
                out.append(int(token))
        except ValueError:
            raise SpecError(f"{option}: {token!r} is not a sector id or row:col") from None
        if not 0 <= out[-1] < arena.n_sectors:
            raise SpecError(f"{option}: sector {out[-1]} is off the grid of {arena.name!r}")
        if arena.obstacle_mask[out[-1]]:
            raise SpecError(f"{option}: sector {token} is an obstacle")
    return np.array(out, dtype=np.int64)


def cmd_predict(args: argparse.Namespace, console: Console) -> int:
    """``tournament predict``: one prediction, summarised and drawn."""
    from tournament.plots import prediction_figure
    from tournament.predictor import Situation

    arena = arena_registry().resolve(args.arena)
    predictor = predictor_registry().create(args.predictor)
    positions = parse_sectors(args.positions, arena, "--positions")
    prev = parse_sectors(args.prev, arena, "--prev")
    own = parse_sectors(args.own, arena, "--own")
    if positions is None or len(positions) == 0:
        raise SpecError("--positions: give at least one sector")
    if prev is not None and len(prev) != len(positions):
        raise SpecError(f"--prev: {len(prev)} sectors for {len(positions)} positions")
    team = Team(args.team) if args.team else predictor.teams[0]
    situation = Situation(positions, team, enemy_prev=prev, own=own)
    prediction = predictor.predict(arena, situation, args.horizon)
    mass = prediction.sum(axis=2)
    best = prediction.argmax(axis=2)
    best_p = np.take_along_axis(prediction, best[:, :, None], axis=2)[:, :, 0]
    dist = np.where(np.isfinite(arena.dist_to_dz), arena.dist_to_dz, 0.0)
    expected = (prediction * dist).sum(axis=2)
    out = args.out or f"reports/predictions/{arena.name}-{predictor.name}.png"
    path = prediction_figure(arena, prediction, positions, out,
                             title=f"{predictor.label} on {arena.name}: {team.value}s")
    summary = {
        "arena": arena.name,
        "predictor": predictor.label,
        "team": team.value,
        "horizon": args.horizon,
        "positions": positions.tolist(),
        "mass": mass.tolist(),
        "most_probable": best.tolist(),
        "most_probable_p": best_p.tolist(),
        "expected_dz_distance": expected.tolist(),
        "figure": str(path),
    }
    if args.json:
        sys.stdout.write(json.dumps(summary) + "\n")
        return 0
    table = Table(title=f"{predictor.label} on {arena.name}: {len(positions)} {team.value}s")
    table.add_column("stage", justify="right")
    for j in range(len(positions)):
        table.add_column(f"unit {j}: most probable (p), distance to DZ", overflow="fold")
    table.add_column("total mass", justify="right")
    for t in range(args.horizon):
        cells = []
        for j in range(len(positions)):
            r, c = arena.coords(int(best[t, j]))
            cells.append(f"{best[t, j]} [{r}, {c}] ({best_p[t, j]:.2f}), {expected[t, j]:.2f}")
        table.add_row(str(t + 1), *cells, f"{mass[t].sum():.6f}")
    console.print(table)
    console.print(f"heat map: {path}")
    return 0


def cmd_arenas(args: argparse.Namespace, console: Console) -> int:
    """``tournament arenas``: what is registered."""
    registry = arena_registry()
    items: list[dict[str, Any]] = []
    failed = False
    for entry in registry:
        arena = registry.describe(entry.name)
        if isinstance(arena, TournamentError):
            failed = True
            items.append({"name": entry.name, "plugin": entry.plugin, "error": str(arena)})
            continue
        data = arena.to_dict()
        data["name"] = entry.name
        data["plugin"] = entry.plugin
        data["digest"] = arena.digest
        items.append(data)
    if args.json:
        sys.stdout.write(json.dumps(items, indent=2) + "\n")
        return 2 if failed else 0
    table = Table(title="Registered arenas")
    for col in ("name", "grid", "d v a", "moves", "steps", "plugin", "description"):
        table.add_column(col, overflow="fold")
    for item in items:
        if "error" in item:
            continue
        table.add_row(
            item["name"], f"{item['width']} x {item['height']}",
            f"{item['defenders']['count']} v {item['attackers']['count']}",
            str(item["neighbourhood"]), str(item["max_steps"]), item["plugin"],
            escape(item["description"]),
        )
    console.print(table)
    errors = Console(stderr=True)
    for item in items:
        if "error" in item:
            errors.print(f"[bold red]error:[/bold red] arena {escape(item['name'])!r} of plugin "
                         f"{escape(item['plugin'])!r} cannot be loaded: {escape(item['error'])}",
                         highlight=False, soft_wrap=True)
    return 2 if failed else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``tournament`` command; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    console = Console()
    errors = Console(stderr=True)
    try:
        return args.run(args, console)
    except TournamentError as exc:
        errors.print(f"[bold red]error:[/bold red] {escape(str(exc))}", highlight=False,
                     soft_wrap=True)
        return 2
    except sqlite3.Error as exc:  # the database failed under us (damaged, locked, full)
        errors.print(f"[bold red]error:[/bold red] {escape(str(store_error(Path(args.db), exc)))}",
                     highlight=False, soft_wrap=True)
        return 2
    except OSError as exc:  # a file the command was told to write or read
        where = f"{exc.filename}: " if exc.filename else ""
        errors.print(f"[bold red]error:[/bold red] {escape(where + (exc.strerror or str(exc)))}",
                     highlight=False, soft_wrap=True)
        return 2
    except KeyboardInterrupt:
        errors.print("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
