"""The ``tournament`` command."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from tournament import __version__
from tournament.engine import DEFAULT_TIME_LIMIT, play_match
from tournament.errors import TournamentError
from tournament.plugins import arena_registry, plugin_distributions, strategy_registry
from tournament.render import board, summary_table
from tournament.strategy import Team

DEFAULT_ARENA = "thesis-300"
DEFAULT_DEFENDER = "assign"
DEFAULT_ATTACKER = "scripted"


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is negative")
    return value


def _positive_int(text: str) -> int:
    value = _non_negative_int(text)
    if value == 0:
        raise argparse.ArgumentTypeError("must be at least 1")
    return value


def _seconds(text: str) -> float | None:
    if text.lower() in ("none", "off", "0"):
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{value} is not a positive number of seconds")
    return value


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
    play.add_argument("--max-steps", type=_positive_int, default=None,
                      help="override the arena's max_steps")
    play.add_argument("--time-limit", type=_seconds, default=DEFAULT_TIME_LIMIT,
                      help=f"seconds per strategy step, or 'none' (default {DEFAULT_TIME_LIMIT})")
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
    return parser


def cmd_play(args: argparse.Namespace, console: Console) -> int:
    """``tournament play``: one match."""
    arena = arena_registry().resolve(args.arena)
    strategies = strategy_registry()
    defender = strategies.create(args.defender, Team.DEFENDER)
    attacker = strategies.create(args.attacker, Team.ATTACKER)
    record = play_match(arena, defender, attacker, args.seed, time_limit=args.time_limit,
                        max_steps=args.max_steps)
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


def cmd_strategies(args: argparse.Namespace, console: Console) -> int:
    """``tournament strategies``: what is registered."""
    registry = strategy_registry()
    dists = plugin_distributions()
    items = []
    for entry in registry:
        cls = entry.obj
        items.append({
            "name": entry.name,
            "teams": [t.value for t in cls.teams],
            "plugin": entry.plugin,
            "distribution": dists.get(entry.plugin),
            "description": cls.summary(),
            "class": f"{cls.__module__}.{cls.__qualname__}",
            "parameters": [p.to_dict() for p in cls.parameters()],
        })
    if args.json:
        sys.stdout.write(json.dumps(items, indent=2) + "\n")
        return 0
    table = Table(title="Registered strategies")
    for col in ("name", "plays", "plugin", "description", "parameters"):
        table.add_column(col, overflow="fold")
    for item in items:
        plugin = item["plugin"] + (f" ({item['distribution']})" if item["distribution"] else "")
        table.add_row(item["name"], ", ".join(item["teams"]), plugin,
                      escape(item["description"]), escape(_param_text(item["parameters"])) or "-")
    console.print(table)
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
        return 1 if failed else 0
    table = Table(title="Registered arenas")
    for col in ("name", "grid", "d v a", "moves", "steps", "plugin", "description"):
        table.add_column(col, overflow="fold")
    for item in items:
        if "error" in item:
            table.add_row(item["name"], "", "", "", "", item["plugin"],
                          f"[red]{escape(item['error'])}[/red]")
            continue
        table.add_row(
            item["name"], f"{item['width']} x {item['height']}",
            f"{item['defenders']['count']} v {item['attackers']['count']}",
            str(item["neighbourhood"]), str(item["max_steps"]), item["plugin"],
            escape(item["description"]),
        )
    console.print(table)
    return 1 if failed else 0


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
    except KeyboardInterrupt:
        errors.print("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
