"""Tournament throughput (targets: 1,000 baseline matches on the small arena with 2 jobs in
under 30 s; at least 1.7x the serial throughput on a CPU-bound LP tournament; scheduling and
storing under 5 ms per match, median)."""

from __future__ import annotations

import itertools
import time

import numpy as np

from tournament.runs.config import TournamentConfig
from tournament.runs.runner import run_tournament
from tournament.runs.store import Store

BASELINES = TournamentConfig(
    defenders=("stay", "greedy", "assign", "assign:target=position"),
    attackers=("scripted", "drone", "random-walk", "scripted:wander=0.0", "drone:speed=0.5"),
    arenas=("small",), seeds=50, name="baselines")


def test_thousand_baseline_matches_two_jobs(benchmark, tmp_path):
    """1,000 matches of baseline strategies on the small arena, --jobs 2, into SQLite."""
    counter = iter(range(100))

    def run():
        with Store(tmp_path / f"b{next(counter)}.sqlite") as store:
            return run_tournament(store, BASELINES, jobs=2)

    result = benchmark.pedantic(run, rounds=2, iterations=1)
    assert result.played == 1000 and result.errors == result.faults == 0
    benchmark.extra_info["matches"] = result.played


def test_lp_tournament_parallel_speedup(benchmark, tmp_path):
    """The same CPU-bound LP tournament serially and on 2 worker processes, side by side."""
    config = TournamentConfig(defenders=("lp-defense",), attackers=("scripted", "lp-attack"),
                              arenas=("thesis-300",), seeds=30, name="lp")
    walls = {}

    def run():
        for jobs in (1, 2):
            with Store(tmp_path / f"lp{jobs}-{time.monotonic_ns()}.sqlite") as store:
                t0 = time.perf_counter()
                result = run_tournament(store, config, jobs=jobs,
                                        executor="serial" if jobs == 1 else "pool")
                walls.setdefault(jobs, []).append(time.perf_counter() - t0)
                assert result.errors == result.faults == 0

    benchmark.pedantic(run, rounds=2, iterations=1)
    serial, parallel = np.median(walls[1]), np.median(walls[2])
    benchmark.extra_info["serial_s"] = round(float(serial), 3)
    benchmark.extra_info["jobs2_s"] = round(float(parallel), 3)
    benchmark.extra_info["speedup"] = round(float(serial / parallel), 3)


def test_overhead_per_match(benchmark, tmp_path):
    """Scheduling and storing per match, without the match itself: one-step stay-vs-stay
    matches run serially, minus each match's own play time."""
    config = TournamentConfig(defenders=("stay",), attackers=("stay",), arenas=("small",),
                              seeds=300, max_steps=1, name="overhead")
    overheads = []

    def run():
        marks = []
        with Store(tmp_path / f"o{time.monotonic_ns()}.sqlite") as store:
            run_tournament(store, config, executor="serial",
                           on_match=lambda t, r: marks.append((time.perf_counter(), r["wall_s"])),
                           on_start=lambda total, stored: marks.append((time.perf_counter(), 0)))
        for (t_prev, _), (t_now, play) in itertools.pairwise(marks):
            overheads.append(t_now - t_prev - play)

    benchmark.pedantic(run, rounds=2, iterations=1)
    benchmark.extra_info["overhead_median_ms"] = round(1e3 * float(np.median(overheads)), 3)
    benchmark.extra_info["overhead_p95_ms"] = round(1e3 * float(np.quantile(overheads, 0.95)), 3)
