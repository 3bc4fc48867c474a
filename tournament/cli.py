"""The ``tournament`` command."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from tournament import __version__
from tournament.engine import DEFAULT_TIME_LIMIT, play_match
from tournament.errors import SpecError, TournamentError
from tournament.plugins import (
    arena_registry,
    plugin_distributions,
    predictor_registry,
    strategy_registry,
)
from tournament.render import board, summary_table
from tournament.strategy import Team
from tournament.variant import parse_variant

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
    plan.add_argument("--json", action="store_true", help="print the result as JSON")
    plan.set_defaults(run=cmd_plan)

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
    predict.add_argument("--horizon", type=_positive_int, default=6,
                         help="stages to predict, N_p (default 6)")
    predict.add_argument("--out", help="PNG file for the heat map "
                                       "(default reports/predictions/ARENA-PREDICTOR.png)")
    predict.add_argument("--json", action="store_true", help="print the summary as JSON")
    predict.set_defaults(run=cmd_predict)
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


def cmd_plan(args: argparse.Namespace, console: Console) -> int:
    """``tournament plan``: one planning step from a state file."""
    from tournament.plan import load_state, plan_step

    arena = arena_registry().resolve(args.arena)
    strategies = strategy_registry()
    cls = strategies.get(parse_variant(args.strategy).name)
    team = Team(args.team) if args.team else cls.teams[0]
    strategy = strategies.create(args.strategy, team)
    state = load_state(args.state, arena)
    result = plan_step(arena, strategy, team, state)
    if args.json:
        sys.stdout.write(json.dumps(result) + "\n")
        return 0
    own = state["defenders" if team is Team.DEFENDER else "attackers"]
    table = Table(title=f"{strategy.label} on {arena.name}: one {team.value} step")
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


def cmd_predictors(args: argparse.Namespace, console: Console) -> int:
    """``tournament predictors``: what is registered."""
    registry = predictor_registry()
    items = []
    for entry in registry:
        cls = entry.obj
        items.append({
            "name": entry.name,
            "predicts": [t.value for t in cls.teams] if isinstance(cls.teams, tuple) else None,
            "plugin": entry.plugin,
            "description": cls.summary(),
            "class": f"{cls.__module__}.{cls.__qualname__}",
            "parameters": [p.to_dict() for p in cls.parameters()],
        })
    if args.json:
        sys.stdout.write(json.dumps(items, indent=2) + "\n")
        return 0
    table = Table(title="Registered enemy predictors")
    for col in ("name", "predicts", "plugin", "description", "parameters"):
        table.add_column(col, overflow="fold")
    for item in items:
        predicts = ", ".join(item["predicts"]) if item["predicts"] else "as its parts"
        table.add_row(item["name"], predicts, item["plugin"], escape(item["description"]),
                      escape(_param_text(item["parameters"])) or "-")
    console.print(table)
    return 0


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
