"""The figures of docs/scaling.md that this machine can measure: what each match costs the
process that holds the store and the Dask scheduler (matches of one step, so that the match
itself costs next to nothing), what a worker sends back per match, how fast the store takes
matches, and what the database holds per match."""

from __future__ import annotations

import dataclasses
import os
import pickle
import resource
import statistics
import time
from collections.abc import Callable
from typing import Any

import pytest

from tournament.runs import runner
from tournament.runs.config import TournamentConfig
from tournament.runs.store import Store, stored_form

TINY = TournamentConfig(defenders=("stay",), attackers=("stay", "drone"), arenas=("small",),
                        max_steps=1, name="tiny")
"""Matches of one step each: what is left is the cost of running a match, not playing it."""
SIZES = (50, 250)
"""Seeds of the two runs whose difference gives the cost of one more match (the start of the
pool or cluster cancels out): 100 and 500 matches."""


def _cpu_self() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _timed(fn: Callable[..., Any], seconds: list[float]) -> Callable[..., Any]:
    def timed(*args: Any, **kwargs: Any) -> Any:
        t0 = time.thread_time()
        try:
            return fn(*args, **kwargs)
        finally:
            seconds.append(time.thread_time() - t0)

    return timed


@pytest.mark.parametrize("executor", ["pool", "dask"])
def test_parent_cost_per_match(benchmark, tmp_path, executor):
    """CPU of this process (with Dask: the client, the local scheduler and the store) and the
    wall time per match on 2 workers, from the difference of a run of 100 matches and one of
    500; and the store's write time per match."""
    kwargs = {}
    if executor == "dask":
        pytest.importorskip("dask.distributed")
        kwargs = {"dask": "local"}
    runs: dict[int, tuple[float, float]] = {}
    stored: list[float] = []

    def run():
        for seeds in SIZES:
            config = dataclasses.replace(TINY, seeds=seeds)
            with Store(tmp_path / f"{executor}-{seeds}-{time.monotonic_ns()}.sqlite") as store:
                store.add_matches = _timed(  # type: ignore[method-assign]
                    store.add_matches, stored)
                cpu, t0 = _cpu_self(), time.perf_counter()
                result = runner.run_tournament(store, config, jobs=2, **kwargs)
                runs[config.total] = (time.perf_counter() - t0, _cpu_self() - cpu)
            assert result.played == config.total and result.errors == result.faults == 0

    benchmark.pedantic(run, rounds=1, iterations=1)
    (few, (wall_a, cpu_a)), (many, (wall_b, cpu_b)) = sorted(runs.items())
    benchmark.extra_info["wall_ms_per_match"] = round(1e3 * (wall_b - wall_a) / (many - few), 3)
    benchmark.extra_info["parent_cpu_ms_per_match"] = round(1e3 * (cpu_b - cpu_a)
                                                            / (many - few), 3)
    benchmark.extra_info["start_s"] = round(wall_a - few * (wall_b - wall_a) / (many - few), 2)
    # the store writes a block of finished matches a transaction (tournament.runs.writes)
    benchmark.extra_info["store_write_ms_per_match"] = round(1e3 * sum(stored) / (few + many), 4)
    benchmark.extra_info["store_writes"] = len(stored)
    benchmark.extra_info["load_average_1min"] = round(os.getloadavg()[0], 2)


def test_what_a_match_sends_and_stores(benchmark, tmp_path):
    """One seed of the default tournament (48 matches): bytes of each row as a worker sends
    it (pickled, in stored form), and of the database per match, per arena."""
    config = TournamentConfig(seeds=1, name="sizes")
    sizes: dict[str, dict[str, list[int]]] = {}

    def run():
        path = tmp_path / f"sizes-{time.monotonic_ns()}.sqlite"
        with Store(path) as store:
            result = runner.run_tournament(store, config, jobs=2)
            rows = store.db.execute(
                "SELECT arena, length(outcome) + length(planning) + length(record) "
                "FROM matches WHERE run_id = ?", (result.run.id,)).fetchall()
            for arena, json_bytes in rows:
                sizes.setdefault(arena, {"json": [], "sent": []})["json"].append(json_bytes)
            pages = store.db.execute("PRAGMA page_count").fetchone()[0]
            page = store.db.execute("PRAGMA page_size").fetchone()[0]
        with Store(path, readonly=True) as store:
            for m in store.matches(result.run.id, records=True):
                sent = pickle.dumps(stored_form(m), pickle.HIGHEST_PROTOCOL)
                sizes[m["arena"]]["sent"].append(len(sent))
        return pages * page / result.played

    per_match = benchmark.pedantic(run, rounds=1, iterations=1)
    benchmark.extra_info["db_bytes_per_match"] = round(per_match)
    for arena, found in sizes.items():
        benchmark.extra_info[f"{arena}_sent_bytes_median"] = statistics.median(found["sent"])
        benchmark.extra_info[f"{arena}_sent_bytes_max"] = max(found["sent"])
        benchmark.extra_info[f"{arena}_json_bytes_median"] = statistics.median(found["json"])
