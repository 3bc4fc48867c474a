"""``tournament check SPEC``: the conformance kit (``tournament.testing``) on the command line."""

from __future__ import annotations

import argparse
import sys
import time
from contextlib import nullcontext

from tournament.cli.common import (
    isolation_arguments,
    json_text,
    non_negative_int,
    positive_int,
    seconds,
)

PLAIN_EVERY = 5.0
"""Seconds between plain progress lines (on stderr) when the output is not a terminal."""

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any

    from rich.console import Console

# The handler imports the rest itself: that keeps the command's start-up fast.


def register(sub: Any) -> None:
    """Add the ``check`` command to the subcommand parser."""
    check = sub.add_parser(
        "check", help="check that a strategy plays by the rules (for plugin authors)",
        description="Play a strategy on every shipped arena for each team it declares, twice "
                    "with one seed, where a tournament would play it, and report in plain "
                    "words what is wrong: illegal or missing moves, errors, time-outs, "
                    "non-determinism, slow steps, undocumented or badly typed parameters, a "
                    "docstring without a description line, failure to start. Exit 1 when "
                    "problems are found, 2 on bad input.")
    check.add_argument("spec", metavar="SPEC", help="a registered strategy, NAME[:k=v,...]")
    check.add_argument("--arenas", nargs="+", metavar="ARENA",
                       help="arena names or .toml paths (default: every shipped arena)")
    check.add_argument("--seed", type=non_negative_int, default=0, help="the match seed")
    check.add_argument("--max-steps", type=positive_int, default=None,
                       help="override every arena's max_steps")
    check.add_argument("--time-limit", type=seconds, default=10.0,
                       help="seconds per strategy step, or none (default 10)")
    isolation_arguments(check)
    check.add_argument("--json", action="store_true", help="print the report as JSON")
    check.set_defaults(run=cmd_check)


def cmd_check(args: argparse.Namespace, console: Console) -> int:
    """Run the conformance checks on one strategy; 1 if it has problems."""
    from rich.markup import escape
    from rich.table import Table

    from tournament.testing import check_strategy  # here, so that --help stays quick

    kwargs: dict[str, Any] = {}
    if args.memory_limit is not None:
        kwargs["memory_limit"] = args.memory_limit
    live = not args.json and console.is_terminal
    status = console.status(f"checking {args.spec}") if live else nullcontext()
    said = [-PLAIN_EVERY]  # the first match is said at once, then one line in 5 s at most

    def progress(done: int, total: int, doing: str) -> None:
        text = f"checking {args.spec}: {doing} ({done + 1} of {total})"
        if live:
            status.update(text)  # type: ignore[union-attr]
        elif not args.json and time.monotonic() - said[0] >= PLAIN_EVERY:
            said[0] = time.monotonic()
            print(text, file=sys.stderr, flush=True)  # the report alone on stdout

    with status:
        report = check_strategy(args.spec, arenas=args.arenas, seed=args.seed,
                                max_steps=args.max_steps, time_limit=args.time_limit,
                                isolation=args.isolation, progress=progress, **kwargs)
    if args.json:
        sys.stdout.write(json_text(report.to_dict(), 2) + "\n")
        return 0 if report.ok else 1
    table = Table(title=f"{report.strategy} (isolation {report.isolation})")
    for column in ("team", "arena", "status", "steps", "mean step", "max step"):
        table.add_column(column, justify="right" if "step" in column else "left")
    for p in report.played:
        timed = p.steps > 0 or p.status == "normal"  # else no step of it ended
        table.add_row(p.team, p.arena, p.status, str(p.steps),
                      f"{p.mean_step_s * 1e3:.2f} ms" if timed else "-",
                      f"{p.max_step_s * 1e3:.2f} ms" if timed else "-")
    console.print(table)
    if report.ok:
        played = len(report.played)
        console.print(f"[green]no problems[/green] in {played} match"
                      f"{'' if played == 1 else 'es'}, each played twice")
        return 0
    console.print(f"[bold red]{len(report.problems)} problem(s):[/bold red]")
    for problem in report.problems:
        console.print(f"- {escape(problem.text())}", highlight=False, soft_wrap=True)
    return 1
