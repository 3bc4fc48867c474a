"""Written and replayed results: ``tournament report``, ``reproduce``, ``bench``, ``replay``."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from tournament.cli.common import Steps, bounded_int, db_argument, positive_int
from tournament.errors import SpecError, TournamentError
from tournament.limits import MAX_SEEDS

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any

    from rich.console import Console

# The handlers import the rest themselves: that keeps the command's start-up fast.


def register(sub: Any) -> None:
    """Add the commands of this module to the subcommand parser."""
    report = sub.add_parser("report", help="write a run's report (Markdown and HTML)",
                            description="Write DIR/report.md and a self-contained "
                                        "DIR/index.html with tables and figures of a run.")
    report.add_argument("run_name", nargs="?", metavar="RUN",
                        help="run name or id (default: latest)")
    report.add_argument("--out", help="directory (default reports/RUN)")
    db_argument(report)
    report.set_defaults(run=cmd_report)

    reproduce = sub.add_parser(
        "reproduce", help="reproduce the thesis's chapter 5",
        description="Play the six experiments of the thesis's chapter 5 and its Cornell-engine "
                    "latency and drop sweep, over --seeds seeds each, and write "
                    "reports/thesis/report.md and report.html: thesis beside measurement.")
    reproduce.add_argument("--seeds", type=bounded_int(1, MAX_SEEDS), default=20,
                           help="matches per experiment (default 20)")
    reproduce.add_argument("--jobs", type=bounded_int(1, 1024), default=os.cpu_count() or 1,
                           help="worker processes (default: the number of cores)")
    reproduce.add_argument("--out", default="reports/thesis", help="directory of the report")
    reproduce.add_argument("--db", default=None,
                           help="keep the runs in this results database (default: none kept)")
    reproduce.set_defaults(run=cmd_reproduce)

    bench = sub.add_parser(
        "bench", help="run the benchmarks and write their report",
        description="Run the benchmark suites of benchmarks/ and the scaling runs, and write "
                    "reports/benchmarks/report.md and index.html (from the source checkout).")
    bench.add_argument("--quick", action="store_true", help="fewer sizes and rounds")
    bench.add_argument("--select", metavar="EXPR",
                       help="run only the benchmarks this pytest -k expression selects "
                            "(e.g. step_cost); the scaling runs are always made")
    bench.add_argument("--out", default="reports/benchmarks", help="directory of the report")
    bench.set_defaults(run=cmd_bench)

    replay = sub.add_parser("replay", help="play a stored match back",
                            description="Play a stored match back step by step in the "
                                        "terminal, or write it as an animated GIF.")
    replay.add_argument("match", nargs="?", type=positive_int,
                        help="match id (tournament export lists them)")
    replay.add_argument("--record", help="a match record JSON file (tournament play --json)")
    replay.add_argument("--arena", help="arena name or file, if the record's is not registered")
    replay.add_argument("--gif", help="write an animation to this file instead")
    replay.add_argument("--delay", type=float, default=0.25, help="seconds per step (terminal)")
    db_argument(replay)
    replay.set_defaults(run=cmd_replay)


def cmd_report(args: argparse.Namespace, console: Console) -> int:
    """``tournament report``: a run as Markdown and HTML."""
    from rich.markup import escape

    from tournament.files import output_folder
    from tournament.report import write_report
    from tournament.store import Store

    with Store(args.db, readonly=True) as store:
        run = store.run(args.run_name)
        out = output_folder(args.out or Path("reports") / run.name, "--out")
        with Steps(console, f"report of {run.name}", 5) as steps:
            md, page = write_report(store, run, out, on_progress=lambda text: steps.advance(
                1, text))
    console.print(f"wrote {escape(str(md))} and {escape(str(page))}")
    return 0


def cmd_reproduce(args: argparse.Namespace, console: Console) -> int:
    """``tournament reproduce``: chapter 5, thesis beside measurement. Its runs go into
    ``--db`` where one is given, else into a database that is thrown away afterwards."""
    import tempfile

    from rich.markup import escape

    from tournament.files import output_folder
    from tournament.store import Store
    from tournament.thesis import reproduce

    output_folder(args.out, "--out")
    with tempfile.TemporaryDirectory() as scratch:
        db = args.db or Path(scratch) / "reproduce.sqlite"
        with Store(db) as store, Steps(console, "reproducing chapter 5") as steps:
            md, page = reproduce(store, Path(args.out), seeds=args.seeds, jobs=args.jobs,
                                 on_progress=lambda text: steps.advance(1, text))
    console.print(f"wrote {escape(str(md))} and {escape(str(page))}")
    return 0


def cmd_bench(args: argparse.Namespace, console: Console) -> int:
    """``tournament bench``: benchmarks and scaling, written up."""
    from rich.markup import escape

    from tournament.bench import write_bench_report
    from tournament.files import output_folder

    output_folder(args.out, "--out")
    with Steps(console, "benchmarking") as steps:
        try:
            md, page = write_bench_report(Path(args.out), quick=args.quick,
                                          select=args.select,
                                          log=lambda text: steps.advance(1, text))
        except RuntimeError as exc:
            raise TournamentError(str(exc)) from None
    console.print(f"wrote {escape(str(md))} and {escape(str(page))}")
    return 0


def _load_replay(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    from tournament.plugins import arena_registry
    from tournament.record import load_record, record_from_data
    from tournament.store import Store

    if args.record:
        record = load_record(Path(args.record))
        data = record.to_dict()
        source = str(args.record)
    elif args.match is not None:
        with Store(args.db, readonly=True) as store:
            data = store.match_record(args.match)
        source = f"match {args.match}"
        record = record_from_data(data, source)
    else:
        raise SpecError("give a MATCH id or --record FILE")
    arena = arena_registry().resolve(args.arena or record.arena)
    if arena.digest != record.arena_digest:
        raise SpecError(f"{source}: arena {arena.name!r} is not the one the match was played on "
                        f"(digest {arena.digest}, record {record.arena_digest}); give --arena")
    for key in ("defender_positions", "attacker_positions"):
        sectors = [s for row in getattr(record, key) for s in row]
        if sectors and not 0 <= min(sectors) <= max(sectors) < arena.n_sectors:
            raise SpecError(f"{source}: {key}: sectors off the grid of arena {arena.name!r} "
                            f"(ids 0-{arena.n_sectors - 1})")
    return arena, data


def cmd_replay(args: argparse.Namespace, console: Console) -> int:
    """``tournament replay``: a stored match, step by step."""
    import time

    from tournament.files import output_file

    if args.gif:
        output_file(args.gif, "--gif", (".gif",))

    from rich.live import Live
    from rich.markup import escape
    from rich.text import Text

    from tournament.record import MatchRecord
    from tournament.render import board, legend, summary_table

    arena, data = _load_replay(args)
    record = MatchRecord.from_dict(data)
    if args.gif:
        from tournament.plots import replay_gif

        with Steps(console, "drawing frames", record.steps + 1) as steps:
            path = replay_gif(arena, data, args.gif, fps=1.0 / max(args.delay, 0.01),
                              on_frame=lambda t, total: steps.advance())
        console.print(f"wrote {escape(str(path))} ({record.steps + 1} frames)")
        return 0
    with Live(console=console, refresh_per_second=20) as live:
        for step in range(record.steps + 1):
            status = record.attacker_status(step)
            header = (f"{escape(record.defender)} vs {escape(record.attacker)} on "
                      f"{escape(record.arena)}, seed {record.seed}: step {step} of "
                      f"{record.steps}; attackers " + ", ".join(status))
            live.update(Text.assemble(header + "\n\n", board(arena, record, step), legend()))
            time.sleep(max(args.delay, 0.0))
    console.print(summary_table(record))
    return 0
