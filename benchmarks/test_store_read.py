"""Reading the README's 100,000-match run back (targets: ``show`` under 3 s the first time and
under 0.5 s with the kept summary; ``matches --json`` and ``export`` stream, the first match
within 0.5 s and memory flat). The database is made once (``large_run``) and kept in pytest's
cache folder; each command runs as a user runs it, in a process of its own, which reports
its own peak memory."""

from __future__ import annotations

import os
import sqlite3
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchmarks.kept import kept_folder
from benchmarks.large_run import build

RUN = """
import sys
from tournament.cli import main
code = main(sys.argv[1:])
with open("/proc/self/status") as status:  # VmHWM: this process's own peak, not its parent's
    peak = next(line.split()[1] for line in status if line.startswith("VmHWM"))
sys.stderr.write(f"\\nmaxrss_kb {peak}\\n")
sys.exit(code)
"""


@pytest.fixture(scope="module")
def large_db(request, tmp_path_factory) -> Path:
    """The 100,000-match database (made on first use, about a minute; kept in pytest's cache
    where there is one)."""
    return build(kept_folder(request, tmp_path_factory, "large-run") / "large.sqlite")


def run_command(args: list[str], first: bytes | None = None, times: int = 1
                ) -> dict[str, float]:
    """Wall seconds, peak memory (MB) and, given ``first``, seconds until it was written
    ``times`` times."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    t0 = time.perf_counter()
    process = subprocess.Popen([sys.executable, "-c", RUN, *args], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, env=env)
    assert process.stdout is not None and process.stderr is not None
    seen, head = None, b""
    while chunk := process.stdout.read1(1 << 16):
        if seen is None and first is not None:
            head = (head + chunk)[-(1 << 16):]
            if head.count(first) >= times:
                seen = time.perf_counter() - t0
    err = process.stderr.read()
    assert process.wait() == 0, err.decode()
    wall = time.perf_counter() - t0
    rss = int(err.rsplit(b"maxrss_kb ", 1)[1])
    out = {"wall_s": round(wall, 3), "peak_mb": round(rss / 1024, 1)}
    if first is not None:
        assert seen is not None
        out["first_row_s"] = round(seen, 3)
    return out


def forget_summary(db: Path) -> None:
    """Drop the summaries the database keeps, so that ``show`` computes anew."""
    with sqlite3.connect(db) as conn:
        conn.execute("DELETE FROM meta WHERE key LIKE 'summary:%'")


def test_show_computed_and_kept(benchmark, large_db):
    """``show`` of the 100,000-match run: computed (the kept summary dropped first), then
    with the summary the first call kept, three times each, alternating."""
    figures: dict[str, list[dict[str, float]]] = {"computed": [], "kept": []}

    def rounds():
        for _ in range(3):
            forget_summary(large_db)
            figures["computed"].append(run_command(["show", "--db", str(large_db)]))
            figures["kept"].append(run_command(["show", "--db", str(large_db)]))

    benchmark.pedantic(rounds, rounds=1, iterations=1)
    for name, runs in figures.items():
        benchmark.extra_info[f"{name}_median_s"] = statistics.median(r["wall_s"] for r in runs)
        benchmark.extra_info[f"{name}_peak_mb"] = max(r["peak_mb"] for r in runs)
    benchmark.extra_info["targets_s"] = {"computed": 3.0, "kept": 0.5}


@pytest.mark.parametrize("command", [["matches", "--json"], ["export", "large"],
                                     ["export", "large", "--format", "json"]],
                         ids=["matches-json", "export-csv", "export-json"])
def test_streaming_first_row(benchmark, large_db, command):
    """Seconds to the first match written, the whole command, and its peak memory."""
    json_out = "--json" in command or "json" in command
    marker, times = (b'{"id": ', 1) if json_out else (b"\n", 2)  # CSV: its header, one row
    result = benchmark.pedantic(run_command, args=([*command, "--db", str(large_db)], marker,
                                                   times), rounds=1, iterations=1)
    benchmark.extra_info.update(result)
    benchmark.extra_info["target_first_row_s"] = 0.5
