"""``tournament play`` (one match) and ``tournament plan`` (one planning step)."""

from __future__ import annotations

import argparse
import sys

from tournament.choices import (
    CAPTURE_RULES,
    DEFAULT_MEMORY_LIMIT,
    DEFAULT_TIME_LIMIT,
    MATCH_BUDGET,
    TEAMS,
)
from tournament.cli.common import (
    bounded_int,
    budget_argument,
    isolation_arguments,
    json_text,
    non_negative_int,
    recipes,
    seconds,
)
from tournament.errors import SpecError
from tournament.game.team import Team
from tournament.limits import MAX_STEPS

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any

    from rich.console import Console

# The handlers import the rest themselves: that keeps the command's start-up fast.

DEFAULT_ARENA = "thesis-300"
DEFAULT_DEFENDER = "assign"
DEFAULT_ATTACKER = "scripted"


def register(sub: Any) -> None:
    """Add the commands of this module to the subcommand parser."""
    play = sub.add_parser("play", help="play one match and show it",
                          description="Play one match between a defender and an attacker.")
    play.add_argument("arena", nargs="?", default=DEFAULT_ARENA,
                      help=f"arena name or path to an arena .toml (default {DEFAULT_ARENA})")
    play.add_argument("defender", nargs="?", default=DEFAULT_DEFENDER,
                      help=f"defender spec NAME[:key=value,...] (default {DEFAULT_DEFENDER})")
    play.add_argument("attacker", nargs="?", default=DEFAULT_ATTACKER,
                      help=f"attacker spec NAME[:key=value,...] (default {DEFAULT_ATTACKER})")
    play.add_argument("--seed", type=non_negative_int, default=0, help="match seed (default 0)")
    play.add_argument("--max-steps", type=bounded_int(1, MAX_STEPS), default=None,
                      help="override the arena's max_steps")
    play.add_argument("--time-limit", type=seconds, default=DEFAULT_TIME_LIMIT,
                      help=f"seconds per strategy step, or 'none' (default {DEFAULT_TIME_LIMIT})")
    budget_argument(play, MATCH_BUDGET)
    play.add_argument("--capture", choices=CAPTURE_RULES, default=None,
                      help="capture rule: sector (the thesis) or adjacent (default: the "
                           "arena's)")
    play.add_argument("--engine", help="simple (default) or cornell[:latency=1,drop=0.1,...]")
    isolation_arguments(play)
    play.add_argument("--json", action="store_true", help="print the match record as JSON")
    play.add_argument("--no-board", action="store_true", help="do not draw the board")
    play.set_defaults(run=cmd_play)

    plan = sub.add_parser(
        "plan", help="solve one planning step from a given state",
        description="Run one step of a strategy (e.g. an LP planner) from a state file.",
    )
    plan.add_argument("arena", help="arena name or path to an arena .toml")
    plan.add_argument("strategy", help="strategy spec NAME[:key=value,...]")
    plan.add_argument("--state", required=True,
                      help='STATE.json: {"defenders": [ids], "attackers": [ids], '
                           '"defenders_prev": [ids], "attackers_prev": [ids]} (*_prev optional)')
    plan.add_argument("--team", choices=TEAMS,
                      help="the side the strategy plays (default: its first)")
    plan.add_argument("--time-limit", type=seconds, default=DEFAULT_TIME_LIMIT,
                      help=f"seconds the step may take, or none (default {DEFAULT_TIME_LIMIT})")
    isolation_arguments(plan)
    plan.add_argument("--json", action="store_true", help="print the result as JSON")
    plan.set_defaults(run=cmd_plan)


def cmd_play(args: argparse.Namespace, console: Console) -> int:
    """``tournament play``: one match, played in a worker process so that nothing a strategy
    does can end the command."""
    # here, not at the top: --help stays fast; what shows the match is loaded while it plays
    import importlib

    from tournament.game.engine_options import engine_from_spec
    from tournament.plugins.manager import arena_registry
    from tournament.runs.pool import play_contained

    arena = arena_registry().resolve(args.arena)
    engine_from_spec(args.engine)
    defender, attacker = recipes(args, arena, (args.defender, Team.DEFENDER),
                                  (args.attacker, Team.ATTACKER))
    task = {"arena": args.arena, "defender": defender.label, "attacker": attacker.label,
            "seed_index": 0, "seed": args.seed, "time_limit": args.time_limit,
            "max_steps": args.max_steps,
            "rules": {"capture": args.capture} if args.capture else {}, "engine": args.engine,
            "isolation": args.isolation,
            "memory_limit": args.memory_limit or DEFAULT_MEMORY_LIMIT,
            "match_budget": args.match_budget}
    row = play_contained(task, meanwhile=lambda: [
        importlib.import_module(m) for m in ("rich.console", "tournament.output.render")])
    # loaded above while the match was played: these only bind the names
    from rich.console import Console
    from rich.markup import escape

    from tournament.game.record import MatchRecord
    from tournament.output.render import board, legend, summary_table

    if row["record"] is None:
        if args.json:
            sys.stdout.write(json_text(row) + "\n")
        blame = f" ({row['at_fault']} at fault)" if row["at_fault"] else ""
        Console(stderr=True, emoji=False).print(f"[bold red]{row['status']}[/bold red]{blame}: "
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
            console.print(legend(console.width))
    return 0 if record.status == "normal" else 1


def cmd_plan(args: argparse.Namespace, console: Console) -> int:
    """``tournament plan``: one planning step from a state file."""
    # here, not at the top: --help stays fast
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from tournament.play.plan import load_state, plan_step
    from tournament.play.seats import StrategyFailed
    from tournament.plugins.manager import arena_registry, strategy_registry
    from tournament.variant import parse_variant

    arena = arena_registry().resolve(args.arena)
    cls = strategy_registry().get(parse_variant(args.strategy).name)
    team = Team(args.team) if args.team else cls.teams[0]
    if parse_variant(args.strategy).params.get("oracle") is True:  # before any probe
        raise SpecError(f"{args.strategy}: oracle=true grants the enemy's script, and a "
                        "single step from a state file has no enemy script to grant: plan it "
                        "without the oracle, with a predictor that needs none")
    (recipe,) = recipes(args, arena, (args.strategy, team))
    state = load_state(args.state, arena)
    try:
        result = plan_step(arena, recipe, team, state, isolation=args.isolation,
                           time_limit=args.time_limit,
                           memory_limit=args.memory_limit or DEFAULT_MEMORY_LIMIT)
    except StrategyFailed as failure:
        Console(stderr=True, emoji=False).print(f"[bold red]{failure.status}[/bold red]: "
                                   f"{escape(str(failure))}", highlight=False)
        return 1
    if args.json:
        sys.stdout.write(json_text(result) + "\n")
        return 0
    own = state["defenders" if team is Team.DEFENDER else "attackers"]
    title = f"{recipe.label} on {arena.name}: one {team.value} step"
    table = Table(title=title, min_width=min(len(title), console.width))
    table.add_column("unit", justify="right")
    table.add_column("from")
    table.add_column("to")
    for i, (a, b) in enumerate(zip(own.tolist(), result["moves"], strict=True)):
        ra, ca = arena.coords(a)
        rb, cb = arena.coords(b)
        table.add_row(str(i), f"{a} [{ra}, {ca}]", f"{b} [{rb}, {cb}]" + (
            "" if a != b else " (stays)"))
    console.print(table)
    # here, not at the top: --help stays fast
    from tournament.output.viewer import figure_label, figure_value

    figures = Table(show_header=False, box=None)
    shown = {k: result[k] for k in ("objective", "status", "integral", "variables",
                                    "constraints", "build_s", "solve_s", "planning_s")
             if result[k] is not None}
    for key, value in {**shown, **{k: v for k, v in result["figures"].items()
                                   if k not in shown}}.items():
        figures.add_row(escape(figure_label(key)), escape(figure_value(key, value)))
    console.print(figures)
    return 0
