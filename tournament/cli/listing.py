"""What is registered: ``tournament arenas``, ``strategies`` and ``predictors``."""

from __future__ import annotations

import argparse
import sys

from tournament.cli.common import json_text
from tournament.errors import TournamentError
from tournament.text import clean_data

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any

    from rich.console import Console

# The handlers import the rest themselves: that keeps the command's start-up fast.


def register(sub: Any) -> None:
    """Add the commands of this module to the subcommand parser."""
    arena = sub.add_parser("arena", help="check and describe one arena (a name or a file)",
                           description="Load an arena, report any fault in it (exit 2), and "
                                       "describe it: geometry, zones, teams, rules, board.")
    arena.add_argument("arena", help="arena name or path to an arena .toml")
    arena.add_argument("--json", action="store_true", help="print the arena as JSON")
    arena.set_defaults(run=cmd_arena)

    arenas = sub.add_parser("arenas", help="list registered arenas",
                            description="List the registered arenas and their geometry.")
    arenas.add_argument("--json", action="store_true", help="print the arenas as JSON")
    arenas.set_defaults(run=cmd_arenas)

    strategies = sub.add_parser("strategies", help="list registered strategies",
                                description="List the registered strategies and parameters.")
    strategies.add_argument("name", nargs="?", help="one strategy: its parameters in full")
    strategies.add_argument("--json", action="store_true", help="print the strategies as JSON")
    strategies.set_defaults(run=cmd_strategies)

    predictors = sub.add_parser("predictors", help="list registered enemy predictors",
                                description="List the registered enemy predictors (G matrices).")
    predictors.add_argument("name", nargs="?", help="one predictor: its parameters in full")
    predictors.add_argument("--json", action="store_true", help="print the predictors as JSON")
    predictors.set_defaults(run=cmd_predictors)


def _print_one(console: Console, item: dict[str, Any], sides: str) -> None:
    """One strategy or predictor in full: where it comes from, what it does, its
    parameters."""
    from rich.markup import escape
    from rich.table import Table

    source = escape(item["plugin"]) + (f", {escape(item['distribution'])}"
                                       if item.get("distribution") else "")
    console.print(f"[bold]{escape(item['name'])}[/bold] ({', '.join(item[sides] or [])}; "
                  f"plugin {source}): {escape(item['description'])}", soft_wrap=True)
    if not item["parameters"]:
        console.print("no parameters")
        return
    table = Table(title="Parameters")
    for col in ("name", "type", "default", "what it does"):
        table.add_column(col, overflow="fold")
    for p in item["parameters"]:
        table.add_row(p["name"], escape(p["type"]), escape(repr(p["default"])),
                      escape(p["doc"] or ""))
    console.print(table)


def list_classes(args: argparse.Namespace, console: Console, registry: Any, *, title: str,
                 sides: str) -> int:
    """List a registry of strategy or predictor classes, for people or as JSON: one compact
    row each, or one class's parameters in full (``args.name``)."""
    # here, not at the top: --help stays fast
    from rich.markup import escape
    from rich.table import Table

    from tournament.params import parameters_of, summary_of  # here: --help stays fast
    from tournament.plugins.manager import plugin_distributions

    dists = plugin_distributions()
    entries = [registry.entry(args.name)] if getattr(args, "name", None) else list(registry)
    items = []
    for entry in entries:
        cls = entry.obj
        teams = cls.teams if isinstance(cls.teams, tuple) else None  # a property: its parts'
        items.append({
            "name": entry.name,
            sides: [t.value for t in teams] if teams is not None else None,
            "plugin": entry.plugin,
            "distribution": dists.get(entry.plugin),
            "description": summary_of(cls),
            "class": f"{cls.__module__}.{cls.__qualname__}",
            "parameters": [p.to_dict() for p in parameters_of(cls)],
        })
    items = clean_data(items)  # a plugin's docstrings and names reach a terminal
    if args.json:
        sys.stdout.write(json_text(items, 2) + "\n")
        return 0
    if getattr(args, "name", None):
        _print_one(console, items[0], sides)
        return 0
    table = Table(title=title, caption=f"tournament {args.command} NAME: one in full")
    table.add_column("name", no_wrap=True)
    table.add_column(sides, overflow="fold")
    table.add_column("description", overflow="fold", ratio=3)
    table.add_column("parameters", overflow="fold", ratio=2)
    for item in items:
        name = item["name"]
        if item["plugin"] not in ("tournament.strategies.plugin", "tournament.arenas"):
            source = item.get("distribution") or item["plugin"]
            name += f"\n[dim](plugin {escape(source)})[/dim]"
        table.add_row(name, ", ".join(item[sides]) if item[sides] else "as its parts",
                      escape(item["description"]),
                      escape(", ".join(p["name"] for p in item["parameters"])) or "-")
    console.print(table)
    return 0


def cmd_strategies(args: argparse.Namespace, console: Console) -> int:
    """``tournament strategies``: what is registered."""
    # here, not at the top: --help stays fast
    from tournament.plugins.manager import strategy_registry

    return list_classes(args, console, strategy_registry(), title="Registered strategies",
                         sides="teams")


def cmd_predictors(args: argparse.Namespace, console: Console) -> int:
    """``tournament predictors``: what is registered."""
    # here, not at the top: --help stays fast
    from tournament.plugins.manager import predictor_registry

    return list_classes(args, console, predictor_registry(),
                         title="Registered enemy predictors", sides="predicts")


def cmd_arenas(args: argparse.Namespace, console: Console) -> int:
    """``tournament arenas``: what is registered."""
    # here, not at the top: --help stays fast
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from tournament.plugins.manager import arena_registry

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
    items = clean_data(items)
    if args.json:
        sys.stdout.write(json_text(items, 2) + "\n")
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
    errors = Console(stderr=True, emoji=False)
    for item in items:
        if "error" in item:
            errors.print(f"[bold red]error:[/bold red] arena {escape(item['name'])!r} of plugin "
                         f"{escape(item['plugin'])!r} cannot be loaded: {escape(item['error'])}",
                         highlight=False, soft_wrap=True)
    return 2 if failed else 0


def cmd_arena(args: argparse.Namespace, console: Console) -> int:
    """``tournament arena``: one arena checked (loading validates it) and described."""
    # here, not at the top: --help stays fast
    import json

    from rich.markup import escape
    from rich.table import Table

    from tournament.output.render import board, legend
    from tournament.plugins.manager import arena_registry

    arena = arena_registry().resolve(args.arena)
    data = clean_data(arena.to_dict() | {"digest": arena.digest, "source": arena.source})
    if args.json:
        sys.stdout.write(json_text(data, 2) + "\n")
        return 0
    table = Table(title=f"Arena {escape(data['name'])} ({escape(data['source'])}): valid",
                  show_header=False)
    table.add_column(style="bold")
    table.add_column(overflow="fold")

    def team(setup: Any) -> str:
        where = ("scripted paths" if setup.paths else
                 f"starts {list(setup.start)}" if setup.start is not None else
                 f"spawn region of {len(setup.spawn or ())} sectors")
        return f"{setup.count} ({where})"

    for key, value in (
            ("description", data["description"] or "-"),  # a plugin's text, cleaned
            ("grid", f"{arena.width} x {arena.height} = {arena.n_sectors} sectors, "
                     f"{arena.neighbourhood}-neighbourhood"),
            ("obstacles", str(len(arena.obstacles))),
            ("defense zone", f"{len(arena.defense_zone)} sectors, centre {arena.dz_centre}"),
            ("low-energy zone", f"{len(arena.low_energy_zone)} sectors"),
            ("defenders", team(arena.defenders)), ("attackers", team(arena.attackers)),
            ("max steps", str(arena.max_steps)), ("rules", json.dumps(arena.rules.to_dict())),
            ("engine", json.dumps(arena.engine) if arena.engine else "simple"),
            ("digest", arena.digest)):
        table.add_row(key, escape(value))
    console.print(table)
    console.print(board(arena))
    console.print(legend(console.width, match=False))
    return 0
