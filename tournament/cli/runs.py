"""Stored runs: ``tournament runs``, ``show`` and ``export``."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from tournament.cli.common import db_argument, print_summary
from tournament.errors import SpecError
from tournament.store import Store
from tournament.summary import summary


def register(sub: Any) -> None:
    """Add the commands of this module to the subcommand parser."""
    runs = sub.add_parser("runs", help="list the runs in a database",
                          description="List the runs stored in a results database.")
    db_argument(runs)
    runs.add_argument("--json", action="store_true", help="print the runs as JSON")
    runs.set_defaults(run=cmd_runs)

    show = sub.add_parser("show", help="show a run's tables",
                          description="Pair tables, leaderboards and planning times of a run.")
    show.add_argument("run_name", nargs="?", metavar="RUN", help="run name or id (default: latest)")
    db_argument(show)
    show.add_argument("--json", action="store_true", help="print the summary as JSON")
    show.set_defaults(run=cmd_show)

    export = sub.add_parser("export", help="export a run's matches",
                            description="Export every stored match of a run as CSV or JSON.")
    export.add_argument("run_name", metavar="RUN", help="run name or id")
    export.add_argument("--format", choices=["csv", "json"], default="csv")
    export.add_argument("--out", help="file to write (default: standard output)")
    db_argument(export)
    export.set_defaults(run=cmd_export)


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
    print_summary(console, data, arenas=True)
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
