"""Stored runs: ``tournament runs``, ``show``, ``compare``, ``matches``, ``delete`` and
``export``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Iterator

from tournament.choices import MATCH_STATUSES
from tournament.cli.common import (
    changed_note,
    db_argument,
    json_text,
    partial_run_note,
    print_summary,
    same_variant,
    standing_run,
)
from tournament.cli.run import default_tournament_text
from tournament.errors import SpecError

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any, TextIO

    from rich.console import Console

    from tournament.runs.store import Store

# The handlers import the rest themselves: that keeps the command's start-up fast.


def register(sub: Any) -> None:
    """Add the commands of this module to the subcommand parser."""
    matches = sub.add_parser("matches", help="list a run's matches (to replay one)",
                             description="List the stored matches of a run, filtered.")
    matches.add_argument("run_name", nargs="?", metavar="RUN",
                         help="run name or id (default: latest)")
    matches.add_argument("--arena", help="only this arena")
    matches.add_argument("--strategy", help="only matches this variant plays in (either side)")
    matches.add_argument("--defender", help="only this defender variant")
    matches.add_argument("--attacker", help="only this attacker variant")
    matches.add_argument("--status", choices=MATCH_STATUSES, metavar="STATUS",
                         help=f"only this status ({', '.join(MATCH_STATUSES)})")
    matches.add_argument("--limit", type=int, default=0, help="at most this many (0: all)")
    db_argument(matches)
    matches.add_argument("--json", action="store_true", help="print the matches as JSON")
    matches.set_defaults(run=cmd_matches, plays=False)

    delete = sub.add_parser("delete", help="delete a run and its matches",
                            description="Delete a stored run and every match of it.")
    delete.add_argument("run_name", metavar="RUN", help="run name or id")
    delete.add_argument("--yes", action="store_true", help="do not ask (required when not "
                                                           "in a terminal)")
    delete.add_argument("--force", action="store_true",
                        help="delete even a run another process is playing")
    db_argument(delete)
    delete.set_defaults(run=cmd_delete, plays=False)

    runs = sub.add_parser("runs", help="list the runs in a database",
                          description="List the runs stored in a results database.")
    db_argument(runs)
    runs.add_argument("--json", action="store_true", help="print the runs as JSON")
    runs.set_defaults(run=cmd_runs, plays=False)

    show = sub.add_parser("show", help="show a run's tables",
                          description="Pair tables, leaderboards and planning times of a run.")
    show.add_argument("run_name", nargs="?", metavar="RUN", help="run name or id (default: latest)")
    db_argument(show)
    show.add_argument("--json", action="store_true", help="print the summary as JSON")
    show.set_defaults(run=cmd_show, plays=False)

    compare = sub.add_parser(
        "compare", help="paired difference of two strategies of one team",
        description="Infiltrations of FIRST minus those of SECOND, two strategies of one team, "
                    "over the matches both played against the same opponents on the same "
                    "arenas and seeds, per arena and overall, with 95 % bootstrap intervals "
                    "over seeds; from one run, or from every run of the database where they "
                    "met (the matches and runs used are named).")
    compare.add_argument("first", metavar="FIRST", help="strategy variant, as the run labels it")
    compare.add_argument("second", metavar="SECOND", help="strategy variant to compare with")
    compare.add_argument("run_name", nargs="?", metavar="RUN",
                         help="run name or id (default: the latest run where both play, with "
                              "every run played under the same rules, limits, engine and "
                              "seeds as it)")
    compare.add_argument("--by", choices=["arena", "opponent"], default="arena",
                         help="one row per arena (default) or per opponent, each pooled over "
                              "the other")
    compare.add_argument("--team", choices=["defender", "attacker"],
                         help="the team both play (needed only when both play both)")
    db_argument(compare)
    compare.add_argument("--json", action="store_true", help="print the comparison as JSON")
    compare.set_defaults(run=cmd_compare, plays=False)

    export = sub.add_parser("export", help="export a run's matches",
                            description="Export every stored match of a run as CSV or JSON.")
    export.add_argument("run_name", metavar="RUN", help="run name or id")
    export.add_argument("--format", choices=["csv", "json"], default="csv")
    export.add_argument("--out", help="file to write (default: standard output)")
    db_argument(export)
    export.set_defaults(run=cmd_export, plays=False)


def cmd_runs(args: argparse.Namespace, console: Console) -> int:
    """``tournament runs``: the runs in a database."""
    # here, not at the top: --help stays fast
    from rich.markup import escape
    from rich.table import Table

    from tournament.runs.store import Store

    with Store(args.db, readonly=True) as store:
        runs = store.runs()
    if args.json:
        sys.stdout.write(json_text([r.to_dict() for r in runs]) + "\n")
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
                      r.finished or (f"[cyan]league stopped: {r.stopped}[/cyan]" if r.stopped
                                     else "[yellow]unfinished[/yellow]"), shape)
    console.print(table)
    standing = standing_run(runs) if runs else None
    latest = "it" if standing is None else (
        f"the latest {'finished ' if standing.finished else ''}run ({escape(standing.name)})")
    console.print(f"{default_tournament_text()} Enter a strategy against {latest} with: "
                  "tournament run --add-defenders SPEC (or --add-attackers, --add-arenas; "
                  "--base RUN for another run).", highlight=False)
    return 0


def cmd_show(args: argparse.Namespace, console: Console) -> int:
    """``tournament show``: a run's tables."""
    # here, not at the top: --help stays fast
    from rich.markup import escape

    from tournament.runs.store import LEAGUE_SAMPLE, Store
    from tournament.runs.summary_cache import run_summary

    with Store(args.db, readonly=True) as store:
        run = store.run(args.run_name)
        data = run_summary(store, run.id)
        league = store.league_answer(run.id)
        changed = changed_of(store, run, fast=True)
    if args.json:
        sys.stdout.write(json_text({"run": run.to_dict(), "summary": data,
                                    "changed_pairings": [list(p) for p in changed]}
                                   | ({"league": league} if league else {})) + "\n")
        return 0
    if league:
        # here, not at the top: --help stays fast
        from tournament.cli.league import print_league

        console.print(f"the league's answer on run [bold]{escape(run.name)}[/bold], as it gave "
                      f"it from {league['used']} matches (`tournament league` again gives it "
                      "anew):", soft_wrap=True)
        print_league(console, league)
    console.print(f"run [bold]{escape(run.name)}[/bold] (id {run.id}"
                  + (", the latest" if args.run_name is None else "")
                  + f"): {run.stored} of {run.total} matches stored"
                  + ("" if run.finished else
                     f"; [cyan]{escape(run.state)}: these tables cover the matches it holds"
                     "[/cyan]" if run.stopped else
                     "; [yellow]unfinished: these tables cover the stored matches only[/yellow]"
                     " (`tournament runs` lists every run)"), soft_wrap=True)
    if league:
        console.print(f"[cyan]{LEAGUE_SAMPLE}[/cyan]", soft_wrap=True)
    if changed:
        console.print(changed_note(run.name, changed), highlight=False, soft_wrap=True)
    print_summary(console, data, arenas=True)
    return 0


_NOT_CONDITIONS = ("defenders", "attackers", "arenas", "seeds", "description")


def _conditions(config: dict[str, Any]) -> str:
    """What a run's matches are played under besides who plays where and how often: runs
    alike in it play seed index i of an arena from the same seed."""
    import json  # here, not at the top: --help stays fast
    return json.dumps({k: v for k, v in config.items() if k not in _NOT_CONDITIONS},
                      sort_keys=True)


def changed_of(store: Store, run: Any, *, fast: bool = False) -> list[tuple[str, str]]:
    """The (defender, attacker) pairings of a run stored from other code or settings than
    would play them now (``stale_pairings``), sorted; none where that cannot be told.
    ``fast``: none, without loading a strategy, where the run's matches were all stored by
    the tool's own code as it is now (``Store.stamp``), as ``show`` and ``matches`` take it."""
    if fast:
        # here, not at the top: --help stays fast
        from tournament.digests import code_stamp

        if store.stamp(run.id) == code_stamp():
            return []
    return sorted({(d, a) for _, d, a in stale_pairings(store, run) or ()})


def stale_pairings(store: Store, run: Any) -> set[tuple[str, str, str]] | None:
    """The (arena, defender, attacker) of a run whose stored matches other code or settings
    played than would play them now (``runner.changed_on_arenas``); None where that cannot
    be told (a strategy or arena of the run is not loaded)."""
    # here, not at the top: --help stays fast
    from tournament.errors import TournamentError
    from tournament.runs.config import TournamentConfig
    from tournament.runs.runner import changed_on_arenas, config_identities

    try:
        config = TournamentConfig.from_dict(run.config, run.name)
        return changed_on_arenas(store, run, config, config_identities(config))
    except (TournamentError, KeyError, TypeError, ValueError):
        return None


def compare_rows(store: Store, run_name: str | None, first: str, second: str,
                 team: str | None) -> tuple[list[dict[str, Any]], str, list[dict[str, Any]],
                                            dict[str, Any]]:
    """The matches a comparison of ``first`` and ``second`` reads: of one run, or (no
    ``run_name``) of every run of the database played under the same conditions (rules,
    limits, engine, tournament seed and pairing) as the latest one holding both, each match
    (arena, defender, attacker, seed index) taken once, from the latest run holding it, and
    only if the code and settings that played it would play it now (a strategy's code may
    have changed since); with the team, the runs used, and what was left out (by run: the
    matches of other code; and the runs whose code could not be checked)."""
    runs = [store.run(run_name)] if run_name is not None else store.runs()
    label_team = team
    if run_name is None:
        holding: dict[tuple[str, str], set[str]] = {}
        for run in runs:
            for t in ("defender", "attacker"):
                if label_team in (None, t) and {first, second} & set(run.config[f"{t}s"]):
                    holding.setdefault((_conditions(run.config), t), set()).update(
                        {first, second} & set(run.config[f"{t}s"]))
        both = [key for key, found in holding.items() if found == {first, second}]
        if both:
            chosen = max(both, key=lambda key: max(
                r.id for r in runs if _conditions(r.config) == key[0]))
            runs = [r for r in runs if _conditions(r.config) == chosen[0]]
    rows: dict[tuple, dict[str, Any]] = {}
    source: dict[tuple, str] = {}
    left: dict[str, Any] = {"other_code": {}, "unchecked": []}
    stale_names: set[str] = set()
    for run in sorted(runs, key=lambda r: r.id, reverse=True):  # the latest copy of a match
        stale = stale_pairings(store, run) if run_name is None else set()
        if stale is None:
            left["unchecked"].append(run.name)
        for m in store.summary_rows(run.id):
            if stale and (m["arena"], m["defender"], m["attacker"]) in stale:
                if {first, second} & {m["defender"], m["attacker"]}:
                    left["other_code"][run.name] = left["other_code"].get(run.name, 0) + 1
                    stale_names |= {first, second} & {m["defender"], m["attacker"]}
                continue
            key = (m["arena"], m["defender"], m["attacker"], m["seed_index"])
            if key not in rows:
                rows[key], source[key] = m, run.name
    listed = list(rows.values())
    # here, not at the top: --help stays fast
    from tournament.runs.summary import common_team

    team = common_team(listed, first, second, team, stale_names)
    other = "attacker" if team == "defender" else "defender"
    plays: dict[str, set] = {first: set(), second: set()}
    for m in listed:
        if m[team] in plays:
            plays[m[team]].add((m["arena"], m[other], m["seed_index"]))
    paired = plays[first] & plays[second]
    used: dict[str, int] = {}
    for key, m in rows.items():
        if m[team] in plays and (m["arena"], m[other], m["seed_index"]) in paired:
            used[source[key]] = used.get(source[key], 0) + 1
    order = {r.name: r.id for r in runs}
    return listed, team, [{"run": name, "matches": used[name]}
                          for name in sorted(used, key=order.__getitem__)], left


def _as_stored(label: str, stored: set[str]) -> str:
    """``label`` as the runs wrote the same variant (``drone:speed=1`` where they hold
    ``drone``), or as given where they hold none or several of it."""
    if label in stored:
        return label
    variant = same_variant()
    wanted = variant(label)
    same = [s for s in stored if variant(s) == wanted]
    return same[0] if len(same) == 1 else label


def _compared(store: Store, args: argparse.Namespace) -> tuple[str, str]:
    """FIRST and SECOND as the runs compared label them; refused if they are one."""
    # here, not at the top: --help stays fast
    from tournament.variant import parse_variant

    runs = [store.run(args.run_name)] if args.run_name is not None else store.runs()
    stored = {label for run in runs for team_key in ("defenders", "attackers")
              for label in run.config.get(team_key, ())}
    first, second = (_as_stored(parse_variant(v).label, stored)
                     for v in (args.first, args.second))
    if first == second:
        raise SpecError(f"compare: FIRST and SECOND are both {first!r}; name two strategies")
    return first, second


def cmd_compare(args: argparse.Namespace, console: Console) -> int:
    """``tournament compare``: a paired difference of two strategies, per arena (or per
    opponent) and overall, from one run or from every run of the database."""
    # here, not at the top: --help stays fast
    import json

    from rich.markup import escape
    from rich.table import Table

    from tournament.output.render import arena_label, difference_text
    from tournament.runs.store import Store
    from tournament.runs.summary import paired_difference

    with Store(args.db, readonly=True) as store:
        args.first, args.second = _compared(store, args)
        rows, team, used, left = compare_rows(store, args.run_name, args.first, args.second,
                                              args.team)
    key = "arena" if args.by == "arena" else ("attacker" if team == "defender" else "defender")
    groups = sorted({m[key] for m in rows if m[team] in (args.first, args.second)})
    result = {g: paired_difference([m for m in rows if m[key] == g], team, args.first,
                                   args.second) for g in groups}
    result["overall"] = paired_difference(rows, team, args.first, args.second)
    matches = sum(u["matches"] for u in used)
    if args.json:
        sys.stdout.write(json.dumps({"run": args.run_name if args.run_name is not None else
                                     (used[0]["run"] if len(used) == 1 else None),
                                     "runs": used, "matches": matches, "team": team,
                                     "left_out": left,
                                     "first": args.first, "second": args.second,
                                     "by": args.by, "differences": result}) + "\n")
        return 0
    better = "fewer" if team == "defender" else "more"
    table = Table(title=f"{escape(args.first)} minus {escape(args.second)}: infiltrations per "
                        f"match ({team}s; {better} is better)",
                  caption="paired over the same opponents and seeds; * where the 95 % interval "
                          "excludes 0")
    for col in (args.by, "paired matches", "difference"):
        table.add_column(col, justify="left" if col == args.by else "right", overflow="fold")
    for group, diff in result.items():
        label = arena_label(group) if args.by == "arena" else group
        table.add_row(escape(label), str(diff["n"]), difference_text(diff))
    console.print(table)
    overall = result["overall"]
    if overall["significant"]:
        good = (overall["mean"] < 0) == (team == "defender")
        winner, loser = (args.first, args.second) if good else (args.second, args.first)
        console.print(f"{escape(winner)} beats {escape(loser)} (95 % interval excludes 0)",
                      highlight=False)
    else:
        console.print("no significant difference overall", highlight=False)
    console.print(f"from {matches} matches of {len(used)} run(s): "
                  + ", ".join(f"{escape(u['run'])} ({u['matches']})" for u in used),
                  highlight=False, soft_wrap=True)
    _print_left_out(console, left)
    return 0


def _print_left_out(console: Console, left: dict[str, Any]) -> None:
    """What ``compare`` left out of the runs it read (``compare_rows``), said."""
    # here, not at the top: --help stays fast
    from rich.markup import escape

    if left["other_code"]:
        console.print("[yellow]left out[/yellow] the matches of these strategies that other "
                      "code or settings played than would play them now: "
                      + ", ".join(f"{escape(name)} ({n})" for name, n in
                                  left["other_code"].items())
                      + " (give the run's name to compare it as it was stored)", soft_wrap=True)
    if left["unchecked"]:
        console.print("[yellow]not checked[/yellow] for changed code (a strategy or arena of "
                      "theirs is not loaded): " + ", ".join(map(escape, left["unchecked"])),
                      soft_wrap=True)


EXPORT_FIELDS = ("id", "arena", "defender", "attacker", "seed_index", "seed", "status",
                 "end_reason", "at_fault", "message", "steps", "infiltrations",
                 "interceptions", "active", "wall_s", "finished")


def cmd_export(args: argparse.Namespace, console: Console) -> int:
    """``tournament export``: every match of a run, as CSV or JSON, written as it is read
    (memory stays flat, and the first row comes at once, however large the run)."""
    # here, not at the top: --help stays fast
    import contextlib
    import csv

    from rich.markup import escape

    from tournament.files import output_file
    from tournament.runs.store import Store

    if args.out:
        output_file(args.out, "--out")
    with Store(args.db, readonly=True) as store, contextlib.ExitStack() as stack:
        run = store.run(args.run_name)
        partial_run_note(run, "exporting the stored matches only")
        matches = store.matches(run.id, records=args.format == "json")
        out = sys.stdout
        if args.out:
            try:
                out = stack.enter_context(open(args.out, "w", encoding="utf-8"))
            except OSError as exc:
                raise SpecError(f"--out {args.out}: cannot write: {exc}") from None
        try:
            if args.format == "json":
                count = write_json_rows(out, {"run": run.to_dict()}, "matches", matches)
            else:
                count = _write_csv(csv.writer(out), matches)
        except OSError as exc:
            if not args.out:
                raise
            raise SpecError(f"--out {args.out}: cannot write: {exc}") from None
    if args.out:
        console.print(f"wrote {count} matches to {escape(args.out)}")
    return 0


def _write_csv(writer: Any, matches: Iterable[dict[str, Any]]) -> int:
    """Export's CSV: a header, then one line per match; the number of matches."""
    outcome_keys = ["attacker_path_lengths", "defender_distance"]
    writer.writerow([*EXPORT_FIELDS, *outcome_keys, "defender_planning_mean_s",
                     "attacker_planning_mean_s"])
    count = 0
    for m in matches:
        count += 1
        o = m["outcome"]
        writer.writerow([m[k] for k in EXPORT_FIELDS]
                        + [";".join(f"{x:.3f}" for x in o.get(k, [])) for k in outcome_keys]
                        + [o.get("planning_mean_s", {}).get(t, "") for t in
                           ("defender", "attacker")])
    return count


def write_json_rows(out: TextIO, head: dict[str, Any], key: str,
                    rows: Iterable[dict[str, Any]]) -> int:
    """Write ``head`` with ``key``: the list of ``rows`` added, and a newline, byte for byte
    as ``json.dumps`` writes it, one row at a time; the number of rows."""
    import json  # here, not at the top: --help stays fast
    out.write(json.dumps(head)[:-1] + (", " if head else "") + json.dumps(key) + ": [")
    count = 0
    for row in rows:
        out.write((", " if count else "") + json_text(row))
        count += 1
    out.write("]}\n")
    return count


MATCH_FIELDS = ("id", "arena", "defender", "attacker", "seed_index", "status", "at_fault",
                "steps", "infiltrations", "interceptions")


def _check_filters(args: argparse.Namespace, config: dict[str, Any], run: str) -> None:
    """Refuse a filter naming an arena or strategy the run does not have (it would show an
    empty list); strategy filters are read as the run labels variants."""
    # here, not at the top: --help stays fast
    from tournament.variant import parse_variant

    strategies = [*config["defenders"], *config["attackers"]]
    for option, known in (("arena", config["arenas"]), ("defender", config["defenders"]),
                          ("attacker", config["attackers"]), ("strategy", strategies)):
        value = getattr(args, option)
        if value is None:
            continue
        if option != "arena":
            value = parse_variant(value).label
            setattr(args, option, value)
        if value not in known:
            raise SpecError(f"--{option} {value}: run {run!r} has no such {option} "
                            f"({', '.join(sorted(set(known)))})")


def _chosen_matches(args: argparse.Namespace, matches: Iterable[dict[str, Any]]
                    ) -> Iterator[dict[str, Any]]:
    """The matches ``matches`` filters choose, with ``MATCH_FIELDS`` and where each was copied
    from (``reused``) only, up to ``--limit``."""
    count = 0
    for m in matches:
        if args.strategy and args.strategy not in (m["defender"], m["attacker"]):
            continue
        if any(value and m[key] != value for key, value in (
                ("arena", args.arena), ("defender", args.defender),
                ("attacker", args.attacker), ("status", args.status))):
            continue
        yield {**{k: m[k] for k in MATCH_FIELDS}, "reused": m["reused"]}
        count += 1
        if args.limit and count >= args.limit:
            return


def cmd_matches(args: argparse.Namespace, console: Console) -> int:
    """``tournament matches``: a run's matches, filtered, with the ids ``replay`` takes."""
    # here, not at the top: --help stays fast
    from rich.markup import escape
    from rich.table import Table

    from tournament.output.render import arena_label
    from tournament.runs.store import Store, db_option

    with Store(args.db, readonly=True) as store:
        run = store.run(args.run_name)
        _check_filters(args, run.config, run.name)
        rows = _chosen_matches(args, store.matches(run.id, details=False, reused=True))
        if args.json:  # written as read: memory stays flat, the first row comes at once
            write_json_rows(sys.stdout, {"run": run.name}, "matches", rows)
            return 0
        shown = list(rows)
        changed = changed_of(store, run, fast=True)
    table = Table(title=f"Matches of {escape(run.name)} ({len(shown)} shown)")
    for col in ("id", "arena", "defender", "attacker", "seed #", "status", "steps", "I", "X",
                "reused from"):
        table.add_column(col, justify="left" if col in ("arena", "defender", "attacker",
                                                        "status") else "right",
                         overflow="fold")
    for m in shown:
        status = m["status"] if m["status"] == "normal" else (
            f"[red]{m['status']}[/red] ({m['at_fault'] or '?'})")
        table.add_row(str(m["id"]), escape(arena_label(m["arena"])), escape(m["defender"]),
                      escape(m["attacker"]), str(m["seed_index"]), status, str(m["steps"]),
                      str(m["infiltrations"]), str(m["interceptions"]),
                      "" if m["reused"] is None else str(m["reused"]))
    console.print(table)
    if changed:
        console.print(changed_note(run.name, changed), highlight=False, soft_wrap=True)
    console.print(f"replay one with: tournament replay ID{db_option(args.db)}, or in the "
                  f"browser: tournament view ID{db_option(args.db)}", highlight=False,
                  markup=False, soft_wrap=True)  # a command to copy: a path never broken
    return 0


def cmd_delete(args: argparse.Namespace, console: Console) -> int:
    """``tournament delete``: a run and its matches (a database that is not there is not
    made)."""
    # here, not at the top: --help stays fast
    from rich.markup import escape

    from tournament.runs.store import Store

    with Store(args.db, readonly=True):
        pass  # refuses, naming the file, a database that does not exist
    with Store(args.db) as store:
        run = store.run(args.run_name)
        if not args.yes:
            if not console.is_terminal:
                raise SpecError(f"delete {run.name!r}: give --yes to delete without asking")
            answer = console.input(f"delete run {escape(run.name)!r} and its {run.stored} "
                                   "matches? [y/N] ")
            if answer.strip().lower() not in ("y", "yes"):
                console.print("nothing deleted")
                return 1
        count = store.delete_run(run.id, force=args.force)
    console.print(f"deleted run {escape(run.name)} and its {count} matches", soft_wrap=True)
    return 0
