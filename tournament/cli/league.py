"""``tournament league``: rank a population too large to play in full, playing the matches
that settle the ranking."""

from __future__ import annotations

import argparse
import os
import sys

from tournament.choices import LEAGUE_TARGETS as TARGETS
from tournament.cli.common import (
    SEED_HELP,
    Steps,
    bounded_int,
    changed_note,
    db_argument,
    isolation_arguments,
    json_text,
    positive_int,
    progress_console,
    seconds,
    tournament_seed,
)
from tournament.errors import EntryError, SpecError
from tournament.limits import MAX_SEEDS, MAX_STEPS

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any

    from rich.console import Console

# The handlers import the rest themselves: that keeps the command's start-up fast.


def register(sub: Any) -> None:
    """Add the ``league`` command to the subcommand parser."""
    league = sub.add_parser(
        "league", help="rank a large population, playing only the matches that settle it",
        description="An adaptive league: from what it has measured it chooses which pairings "
                    "and seeds to play next (in batches, on the same executors as run), until "
                    "the ranking asked for (the Nash support of the meta-game, each team's "
                    "top K, or alpha-rank's top K) is settled with the stated confidence or "
                    "the budget of matches is spent. Every match is an ordinary stored match "
                    "(reused by identity, replayable).")
    league.add_argument("config", nargs="?", metavar="FILE",
                        help="league .toml file: a tournament file whose entries may be grids, "
                             "and a [league] table (default: the default tournament's "
                             "strategies)")
    league.add_argument("--defenders", nargs="+", metavar="SPEC", help="defender variants")
    league.add_argument("--attackers", nargs="+", metavar="SPEC", help="attacker variants")
    league.add_argument("--generate", nargs=2, type=positive_int, metavar=("D", "A"),
                        help="D defender and A attacker variants of the cheap built-ins' "
                             "parameters")
    league.add_argument("--arenas", nargs="+", metavar="ARENA", help="arena names or paths")
    league.add_argument("--seeds", type=bounded_int(1, MAX_SEEDS),
                        help="seed indices a pairing may play on each arena")
    league.add_argument("--seed", type=tournament_seed, help=SEED_HELP)
    league.add_argument("--budget", type=positive_int,
                        help="matches the league may use, played or reused (default: as many "
                             "as the full round robin)")
    league.add_argument("--batch", type=positive_int, help="matches chosen at a time")
    league.add_argument("--target", nargs="+", choices=TARGETS,
                        help="what to settle: the Nash support, each team's top K, its whole "
                             "order, alpha-rank's top K (default: nash top)")
    league.add_argument("--top", type=positive_int, help="the K of each team's top K")
    league.add_argument("--weight-tolerance", type=_tolerance, metavar="W",
                        help="nash: settle each equilibrium weight to within W too (default "
                             "0: the support alone)")
    league.add_argument("--resolution", type=_tolerance, metavar="R",
                        help="infiltrations per match not told apart: top K, a strategy within "
                             "R of the K-th is tied with it; nash, one within R of a best "
                             "response to the equilibrium is in its support (default 0: "
                             "exactly)")
    league.add_argument("--confidence", type=_confidence,
                        help="share of draws a place must hold in to be settled (default 0.95)")
    league.add_argument("--draws", type=bounded_int(4, 10_000),
                        help="payoff matrices drawn to judge the ranking (default 64)")
    league.add_argument("--max-steps", type=bounded_int(1, MAX_STEPS),
                        help="override every arena's max_steps")
    league.add_argument("--time-limit", type=seconds, default=argparse.SUPPRESS,
                        help="seconds per strategy step, or none")
    isolation_arguments(league, default=None)
    league.add_argument("--jobs", type=bounded_int(1, 1024), default=os.cpu_count() or 1,
                        help="worker processes (default: the number of cores)")
    league.add_argument("--dask", metavar="ADDRESS",
                        help="play on Dask: 'local' for a LocalCluster, or tcp://HOST:PORT")
    league.add_argument("--name", help="the league's run name (default: league-DIGEST)")
    db_argument(league)
    league.add_argument("--json", action="store_true", help="print the league's result as JSON")
    league.set_defaults(run=cmd_league)


def _tolerance(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not from 0 to below 1")
    return value


def _confidence(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.5 < value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not above 0.5 and below 1")
    return value


def league_setup(args: argparse.Namespace) -> tuple[Any, Any]:
    """The league's configuration and options from a file and the command line."""
    # here, not at the top: --help stays fast
    from tournament.runs.config import TournamentConfig, run_name_fault
    from tournament.runs.league import LeagueOptions
    from tournament.runs.population import builtin_population, load_league
    from tournament.variant import parse_variant

    if args.config:
        config, options = load_league(args.config)
    else:
        config, options = TournamentConfig(), {}
    changes: dict[str, Any] = {}
    if args.generate:
        if args.defenders or args.attackers:
            raise SpecError("--generate makes the population: give no --defenders or "
                            "--attackers with it")
        defenders, attackers = builtin_population(*args.generate)
        changes["defenders"], changes["attackers"] = tuple(defenders), tuple(attackers)
    for key in ("defenders", "attackers"):
        if getattr(args, key):
            changes[key] = tuple(parse_variant(v).label for v in getattr(args, key))
    for key in ("arenas",):
        if getattr(args, key):
            changes[key] = tuple(getattr(args, key))
    for key in ("seeds", "seed", "max_steps", "isolation", "memory_limit"):
        if getattr(args, key) is not None:
            changes[key] = getattr(args, key)
    if "time_limit" in vars(args):  # given, if only as none (no limit)
        changes["time_limit"] = args.time_limit
    if args.name is not None:
        if fault := run_name_fault(args.name):
            raise SpecError(f"--name {args.name[:40]!r}: {fault}")
        changes["name"] = args.name
    elif changes and not args.config:
        changes["name"] = None
    import dataclasses  # here, not at the top: --help stays fast

    config = dataclasses.replace(config, **changes) if changes else config
    for key, value in (("budget", args.budget), ("batch", args.batch), ("top", args.top),
                       ("confidence", args.confidence), ("draws", args.draws),
                       ("weight_tolerance", args.weight_tolerance),
                       ("resolution", args.resolution)):
        if value is not None:
            options[key] = value
    if args.target:
        options["targets"] = tuple(dict.fromkeys(args.target))
    league_options = LeagueOptions(**options)
    league_options.check()
    return config, league_options


def cmd_league(args: argparse.Namespace, console: Console) -> int:
    """``tournament league``: play a league into the database, then report its ranking."""
    # here, not at the top: --help stays fast
    from tournament.play.seats import stopped_by
    from tournament.runs.league import League, report
    from tournament.runs.runner import check_config, require_dask
    from tournament.runs.store import Store

    if args.dask is not None:  # refused before the database is made
        require_dask()
    config, options = league_setup(args)
    try:
        check_config(config, sized=False)  # before the database is made
    except EntryError as exc:
        given = getattr(args, exc.key, None) or (args.generate
                                                  and exc.key in ("defenders", "attackers"))
        if args.config and not given:  # the entry is the file's
            raise SpecError(f"{args.config}: {exc}") from None
        raise
    status = progress_console()  # progress and notes: stdout holds the tables alone
    with Store(args.db) as store:
        steps = Steps(status, "league")

        def on_batch(league: League) -> None:
            steps.start(steps.total or 0, league.stats.used)
            steps.advance(0, text=f"batch {league.counts['batches']}")

        league = League(store, config, options, jobs=args.jobs, dask=args.dask,
                        on_batch=on_batch, on_start=steps.start,
                        on_match=lambda task, row: steps.advance(status=row["status"]))
        try:
            with steps:
                result = league.run()
        except KeyboardInterrupt:
            word, code = stopped_by()
            status.print(f"[yellow]{word}[/yellow]: every finished match is stored; run the "
                         "same command again to go on")
            return code
        data = report(league, result)
        store.keep_league(result.run.id, data)  # what show and report of the run show first
    if result.changed:
        status.print(changed_note(result.run.name, result.changed), highlight=False,
                     soft_wrap=True)
    for team in ("defenders", "attackers"):
        if options.top >= len(data[team]) and "top" in options.targets:
            status.print(f"note: the league has {len(data[team])} {team}, so each of them "
                         f"is in the top {options.top} (--top)", highlight=False)
    if args.json:
        sys.stdout.write(json_text(data) + "\n")
        return 0
    print_league(console, data)
    return 0


WEIGHT_EPS = 5e-4
"""A Nash weight this far outside its interval, as printed to 3 places, is inside it."""


def _mark(part: dict[str, Any] | None) -> str:
    if part is None:
        return ""
    word = "in" if part["in"] else "out"
    if part.get("settled"):
        return f"[green]{word}[/green]"
    return f"[yellow]{word}?[/yellow] ({part['p']:.0%})"


def _league_row(e: dict[str, Any], data: dict[str, Any]) -> tuple[list[str], bool]:
    """One strategy's row of the league's table, and whether its Nash weight lies outside
    its interval."""
    # here, not at the top: --help stays fast
    from rich.markup import escape

    from tournament.output.render import wrappable

    s = e["score"]
    rank = str(e["rank"])
    if "order" in e:
        rank = (f"[green]{rank}[/green]" if e["order"]["settled"] else
                f"[yellow]{rank}?[/yellow] ({e['order']['p']:.0%})")
    label = escape(wrappable(e["strategy"]))
    if e.get("plays_alike"):
        label += f" [dim](plays as {escape(wrappable(e['plays_alike'][0]))}" + (
            f" and {len(e['plays_alike']) - 1} more" if len(e["plays_alike"]) > 1
            else "") + ")[/dim]"
    row = [rank, label, str(e["matches"]), f"{s['mean']:.2f} [{s['low']:.2f}, {s['high']:.2f}]",
           "{}-{}".format(*e["rank_interval"]),
           _mark(e["top"]) if "top" in data["targets"] else ("in" if e["top"]["in"] else "")]
    apart = False
    if "nash" in data["targets"]:
        n = e["nash"]
        apart = not n["low"] - WEIGHT_EPS <= n["weight"] <= n["high"] + WEIGHT_EPS
        row += [f"{n['weight']:.3f} [{n['low']:.3f}, {n['high']:.3f}]" + ("*" if apart else ""),
                _mark(n)]
    if "alpharank" in data["targets"]:
        row += [f"{e['alpharank']['mass']:.3f}", _mark(e["alpharank"])]
    return row, apart


def print_league(console: Console, data: dict[str, Any]) -> None:
    """The league's tables: per team each strategy's place, its intervals, what is settled."""
    from rich.markup import escape
    from rich.table import Table

    level = f"{data['confidence']:.0%}"
    for team, better in (("defenders", "fewer"), ("attackers", "more")):
        table = Table(title=f"League {team} ({better} infiltrations per match is better)",
                      caption=f"intervals: {level} of {data['draws']} draws of the "
                              "matches the league did not play (of no width where it played "
                              "them all: it ranks the round robin's matches, not the seeds' "
                              "spread that run's tables bootstrap); ?: open, with the share "
                              "of draws that put it in (yellow); unmarked: settled (green)")
        columns = ["rank", "strategy", "matches", "infiltrations", "rank interval",
                   f"top {data['top']}"]
        if "nash" in data["targets"]:
            columns += ["Nash weight", "support"]
        if "alpharank" in data["targets"]:
            columns += ["alpha-rank", f"alpha top {data['top']}"]
        for col in columns:
            table.add_column(col, justify="left" if col == "strategy" else "right",
                             overflow="fold")
        rows = [_league_row(e, data) for e in data[team]]
        for row, _ in rows:
            table.add_row(*row)
        if any(apart for _, apart in rows):
            table.caption = (f"{table.caption}; *: the weight of the estimated payoffs' "
                             "equilibrium lies outside the interval of the draws' own")
        console.print(table)
    if data.get("value"):
        v = data["value"]
        console.print(f"value of the meta-game: {v['mean']:.3f} infiltrations per match "
                      f"[{v['low']:.3f}, {v['high']:.3f}]", highlight=False)
    open_count = sum(not e["settled"] for team in ("defenders", "attackers")
                     for e in data[team])
    console.print(f"league [bold]{escape(data['run']['name'])}[/bold]: used {data['used']} of "
                  f"the round robin's {data['full']} matches ({data['fraction']:.1%}; played "
                  f"{data['played']}, reused {data['reused']}, faults {data['faults']}, errors "
                  f"{data['errors']}) in "
                  f"{data['batches']} batches, {data['wall_s']:.1f} s; stopped: "
                  f"{data['stopped']}; "
                  + ("every place settled" if data["settled"] else
                     f"{open_count} places open") + "; the whole answer in "
                  + ", ".join(f"{share:.0%} of the draws ({target})"
                              for target, share in data["joint"].items()),
                  soft_wrap=True)
