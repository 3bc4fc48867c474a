"""Written and replayed results: ``tournament report``, ``reproduce``, ``bench``, ``replay``."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from tournament.cli.common import (
    DEFAULT_DB,
    Steps,
    bounded_int,
    changed_note,
    db_argument,
    json_text,
    partial_run_note,
    positive_int,
    progress_console,
)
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
                    "reports/thesis/report.md and index.html (the names tournament report "
                    "writes): thesis beside measurement.")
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
                        help="match id (tournament matches lists them)")
    replay.add_argument("--record", help="a match record JSON file (tournament play --json)")
    replay.add_argument("--arena", help="arena name or file, if the record's is not registered")
    replay.add_argument("--gif", help="write an animation to this file instead")
    replay.add_argument("--delay", type=float, default=0.25, help="seconds per step (terminal)")
    db_argument(replay)
    replay.set_defaults(run=cmd_replay)

    view = sub.add_parser(
        "view", help="write a match as an interactive HTML page",
        description="Write one self-contained HTML page (no network needed) that plays a "
                    "stored match, or a match record file, back in the browser: the arena, "
                    "units, trails, events, planning times and the strategies' figures.")
    view.add_argument("match", nargs="?", type=positive_int,
                      help="match id (tournament matches lists them)")
    view.add_argument("--record", help="a match record JSON file (tournament play --json)")
    view.add_argument("--arena", help="arena name or file, if the record's is not registered")
    view.add_argument("--out", help="HTML file to write (default: match-ID.html in the current "
                                    "folder, or the record file's name with .html)")
    view.add_argument("--open", action="store_true", help="open the page in the web browser")
    db_argument(view)
    view.add_argument("--json", action="store_true", help="print the path written as JSON")
    view.set_defaults(run=cmd_view)

    serve = sub.add_parser(
        "serve", help="browse a results database in the web browser (read-only, live)",
        description="Serve a read-only web view of a results database: runs, leaderboards, "
                    "the meta-game, pair tables, matches with filters, compare, and any match "
                    "in the viewer. Pages update themselves while a tournament run writes to "
                    "the database. Nothing is ever written to it.")
    serve.add_argument("db", nargs="?", default=os.environ.get("TOURNAMENT_DB") or DEFAULT_DB,
                       metavar="DB", help=f"SQLite results database (default {DEFAULT_DB}, or "
                                          "$TOURNAMENT_DB)")
    serve.add_argument("--host", default="127.0.0.1",
                       help="address to listen on (default 127.0.0.1: this machine only)")
    serve.add_argument("--port", type=bounded_int(0, 65535), default=8000,
                       help="port (default 8000; 0: any free one)")
    serve.add_argument("--poll", type=float, default=2.0,
                       help="seconds between the pages' checks for new matches (default 2)")
    serve.add_argument("--open", action="store_true", help="open the site in the web browser")
    serve.set_defaults(run=cmd_serve)


def cmd_report(args: argparse.Namespace, console: Console) -> int:
    """``tournament report``: a run as Markdown and HTML."""
    # here, not at the top: --help stays fast
    from rich.markup import escape

    from tournament.cli.runs import changed_of
    from tournament.files import output_folder
    from tournament.output.report import SECTIONS, write_report
    from tournament.runs.store import Store

    with Store(args.db, readonly=True) as store:
        run = store.run(args.run_name)
        if not run.stored:
            raise SpecError(f"run {run.name!r} has no match stored yet: nothing to report")
        out = output_folder(args.out or Path("reports") / run.name, "--out")
        partial_run_note(run, "the report covers the stored matches only")
        changed = changed_of(store, run)
        status = progress_console()
        if changed:
            status.print(changed_note(run.name, changed), highlight=False, soft_wrap=True)
        with Steps(status, f"report of {run.name}", len(SECTIONS)) as steps:
            md, page = write_report(store, run, out, on_progress=lambda text: steps.advance(
                1, text), changed=changed)
    console.print(f"wrote {escape(str(md))} and {escape(str(page))}")
    return 0


def cmd_reproduce(args: argparse.Namespace, console: Console) -> int:
    """``tournament reproduce``: chapter 5, thesis beside measurement. Its runs go into
    ``--db`` where one is given, else into a database that is thrown away afterwards."""
    # here, not at the top: --help stays fast
    import tempfile

    from rich.markup import escape

    from tournament.files import output_folder
    from tournament.output.thesis import reproduce, reproduce_steps
    from tournament.runs.store import Store

    output_folder(args.out, "--out")
    with tempfile.TemporaryDirectory() as scratch:
        db = args.db or Path(scratch) / "reproduce.sqlite"
        with Store(db) as store, Steps(progress_console(), "reproducing chapter 5",
                                       reproduce_steps()) as steps:
            md, page = reproduce(store, Path(args.out), seeds=args.seeds, jobs=args.jobs,
                                 on_progress=lambda text: steps.advance(1, text))
    console.print(f"wrote {escape(str(md))} and {escape(str(page))}")
    return 0


def cmd_bench(args: argparse.Namespace, console: Console) -> int:
    """``tournament bench``: benchmarks and scaling, written up."""
    # here, not at the top: --help stays fast
    from rich.markup import escape

    from tournament.files import output_folder
    from tournament.output.bench import write_bench_report

    output_folder(args.out, "--out")
    with Steps(progress_console(), "benchmarking") as steps:
        try:
            md, page = write_bench_report(Path(args.out), quick=args.quick,
                                          select=args.select,
                                          log=lambda text: steps.advance(1, text))
        except RuntimeError as exc:
            raise TournamentError(str(exc)) from None
    console.print(f"wrote {escape(str(md))} and {escape(str(page))}")
    return 0


def _load_replay(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    # here, not at the top: --help stays fast
    from tournament.game.record import load_record, record_from_data
    from tournament.runs.store import Store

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
    # here, not at the top: --help stays fast
    from tournament.output.viewer import arena_of

    return arena_of(record, source, args.arena), data


def cmd_view(args: argparse.Namespace, console: Console) -> int:
    """``tournament view``: a match as one interactive HTML page."""
    # here, not at the top: --help stays fast
    import sys

    from rich.markup import escape

    from tournament.files import output_file
    from tournament.output.viewer import viewer_page

    if args.out:
        out = Path(args.out)
    elif args.record:
        out = Path(args.record).with_suffix(".html")
    else:
        out = Path(f"match-{args.match}.html" if args.match is not None else "match.html")
    output_file(out, "--out", (".html", ".htm"))
    arena, data = _load_replay(args)
    title = (f"match {args.match}: " if args.match is not None and not args.record else "") + (
        f"{data['defender']} vs {data['attacker']} on {data['arena']}, seed {data['seed']}")
    out.write_text(viewer_page(arena, data, title=title), encoding="utf-8")
    if args.json:
        sys.stdout.write(json_text({"path": str(out.resolve())}) + "\n")
    else:
        console.print(f"wrote {escape(str(out))} ({out.stat().st_size // 1024 + 1} KiB): open "
                      "it in a web browser (keys: space, arrows, home, end)", highlight=False)
    if args.open:
        _open_in_browser(out.resolve().as_uri())
    return 0


def _open_in_browser(address: str) -> None:
    """Open ``address`` in the user's web browser, or say on stderr (``--json`` keeps stdout)
    that none could be found."""
    import webbrowser

    if not webbrowser.open(address):  # no browser this machine knows of (no screen)
        sys.stderr.write(f"no web browser found to open it: open {address} in one\n")


def cmd_serve(args: argparse.Namespace, console: Console) -> int:
    """``tournament serve``: the database's pages until Ctrl-C."""
    # here, not at the top: --help stays fast
    from rich.markup import escape

    from tournament.output.serve import LOOPBACK, make_server, url_of

    if not 0.05 <= args.poll <= 3600:
        raise SpecError(f"--poll {args.poll:g}: must be from 0.05 to 3600 seconds")
    if not Path(args.db).exists():  # the database is this command's argument, not --db
        raise SpecError(f"{args.db}: no such results database (tournament run makes one)")
    try:
        server = make_server(args.db, args.host, args.port, poll=args.poll)
    except OSError as exc:
        raise SpecError(f"--host {args.host} --port {args.port}: cannot listen there: "
                        f"{exc.strerror or exc}") from None
    url = url_of(server)
    console.print(f"serving {escape(str(args.db))} read-only at {url} (Ctrl-C stops)",
                  highlight=False, soft_wrap=True)
    if args.host not in LOOPBACK:
        console.print(f"[yellow]--host {escape(args.host)}: anyone who can reach this address "
                      "can read the results[/yellow]")
    if args.open:
        _open_in_browser(url)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        console.print("stopped")
    finally:
        server.server_close()
    return 0


def cmd_replay(args: argparse.Namespace, console: Console) -> int:
    """``tournament replay``: a stored match, step by step."""
    # here, not at the top: --help stays fast
    import time

    from tournament.files import output_file

    if args.gif:
        output_file(args.gif, "--gif", (".gif",))

    # after the check of --gif, which so fails at once
    from rich.live import Live
    from rich.markup import escape
    from rich.text import Text

    from tournament.game.record import MatchRecord
    from tournament.output.render import board, legend, summary_table

    arena, data = _load_replay(args)
    record = MatchRecord.from_dict(data)
    if args.gif:
        from tournament.output.plots import replay_gif  # matplotlib: for --gif only

        with Steps(progress_console(), "drawing frames", record.steps + 1) as steps:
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
            live.update(Text.assemble(header + "\n\n", board(arena, record, step),
                                      legend(console.width), "\n"))
            if console.is_terminal:  # elsewhere only the last frame is shown: no waiting
                time.sleep(max(args.delay, 0.0))
    console.print(summary_table(record))
    return 0
