"""Every core busy with strategies (targets: ``--jobs 2`` at least 1.9x ``--jobs 1`` on the
default tournament; everything but the strategies' steps under 15 % of the CPU time).

The speed-up is measured side by side: the two runs alternate (1, 2, 2, 1, 1, 2) so that a
change in the machine's load touches both alike, the speed-up is the median of the three
pairs' own (each pair run back to back), and the machine's load average is reported with
them. The CPU shares come from one serial run in this process, counted by thread CPU
time around each strategy's ``step`` and ``start``, the seat's reading of each step's answer,
each match, each store write and the summary."""

from __future__ import annotations

import functools
import os
import pickle
import resource
import statistics
import time
from collections.abc import Callable
from typing import Any

import pytest

from tournament.play import seats
from tournament.plugins.manager import shared_strategy_registry
from tournament.runs import pool, runner
from tournament.runs.config import TournamentConfig
from tournament.runs.store import Store, stored_form
from tournament.runs.summary_cache import run_summary

DEFAULT = TournamentConfig()
"""The default tournament: 4 defenders x 4 attackers x 3 arenas x 20 seeds, 960 matches."""


def _cpu(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


ORDER = (1, 2, 2, 1, 1, 2)
"""The order of the ``--jobs`` runs: three pairs, each run back to back."""


def test_jobs_two_against_one(benchmark, tmp_path):
    """Wall time of the default tournament on 1 and on 2 worker processes, alternating."""
    walls: dict[int, list[float]] = {1: [], 2: []}
    cpu: dict[str, list[float]] = {"parent_s": [], "workers_s": []}
    loads = [os.getloadavg()[0]]

    def rounds():
        for i, jobs in enumerate(ORDER):
            with Store(tmp_path / f"j{jobs}-{i}.sqlite") as store:
                parent, children = _cpu(resource.RUSAGE_SELF), _cpu(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                result = runner.run_tournament(store, DEFAULT, jobs=jobs)
                walls[jobs].append(time.perf_counter() - t0)
                cpu["parent_s"].append(_cpu(resource.RUSAGE_SELF) - parent)
                cpu["workers_s"].append(_cpu(resource.RUSAGE_CHILDREN) - children)
                assert result.played == DEFAULT.total and result.errors == result.faults == 0
            loads.append(os.getloadavg()[0])

    benchmark.pedantic(rounds, rounds=1, iterations=1)
    one, two = statistics.median(walls[1]), statistics.median(walls[2])
    pairs = [a / b for a, b in zip(walls[1], walls[2], strict=True)]  # each pair adjacent
    benchmark.extra_info["jobs1_s"] = [round(w, 2) for w in walls[1]]
    benchmark.extra_info["jobs2_s"] = [round(w, 2) for w in walls[2]]
    benchmark.extra_info["speedup"] = round(statistics.median(pairs), 3)
    benchmark.extra_info["speedup_by_pair"] = [round(r, 3) for r in pairs]
    benchmark.extra_info["speedup_of_medians"] = round(one / two, 3)
    benchmark.extra_info["parent_cpu_s"] = [round(c, 2) for c in cpu["parent_s"]]
    benchmark.extra_info["workers_cpu_s"] = [round(c, 2) for c in cpu["workers_s"]]
    benchmark.extra_info["load_average_1min"] = [round(x, 2) for x in loads]
    benchmark.extra_info["cores"] = os.cpu_count()
    benchmark.extra_info["target"] = 1.9


class _Counters:
    """Thread CPU seconds by kind; a call inside a counted call of its kind (a strategy's step
    calling another's) counts once, as the outer; one of a kind counted ``within`` another
    counts only inside a call of that one."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self.depth: dict[str, int] = {}

    def wrap(self, kind: str, fn: Callable[..., Any], within: str | None = None
             ) -> Callable[..., Any]:
        @functools.wraps(fn)
        def counted(*args: Any, **kwargs: Any) -> Any:
            if self.depth.get(kind) or (within is not None and not self.depth.get(within)):
                return fn(*args, **kwargs)
            self.depth[kind] = 1
            t0 = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[kind] = self.seconds.get(kind, 0.0) + time.thread_time() - t0
                self.calls[kind] = self.calls.get(kind, 0) + 1
                self.depth[kind] = 0

        return counted


def counters_cost(calls: int = 200_000, repeats: int = 5) -> tuple[float, float]:
    """CPU seconds one counted call adds, (inside, outside) what it counts: measured on a
    function that does nothing, the least of ``repeats`` (the least disturbed)."""
    def nothing() -> None:
        return None

    inside, outside = [], []
    for _ in range(repeats):
        counters = _Counters()
        counted = counters.wrap("nothing", nothing)
        t0 = time.thread_time()
        for _ in range(calls):
            nothing()
        t1 = time.thread_time()
        for _ in range(calls):
            counted()
        t2 = time.thread_time()
        bare, held = (t1 - t0) / calls, counters.seconds["nothing"] / calls
        inside.append(held - bare)
        outside.append((t2 - t1) / calls - held)
    return min(inside), min(outside)


@pytest.fixture
def counters(monkeypatch):
    """Counters around every built-in strategy's step, and its making and start, the seat's
    reading of each step's answer, each match, the pipe's pickling of its row, and each
    store claim and write."""
    found = _Counters()
    for entry in shared_strategy_registry():
        # a strategy's constructor is its own code too, run by the seat with its start; only
        # in a match (``_cpu_parts`` takes them out of the matches' time): the run's check of
        # every spec makes each strategy once, which is the run's set-up
        for method, kind in (("step", "step"), ("start", "start"), ("__init__", "start")):
            if method in vars(entry.obj):
                monkeypatch.setattr(entry.obj, method,
                                    found.wrap(kind, vars(entry.obj)[method], within="match"))
    monkeypatch.setattr(seats, "read_answer", found.wrap("answer", seats.read_answer))
    play = pool.play_task

    def play_task(task: dict[str, Any]) -> dict[str, Any]:
        row = found.wrap("match", play)(task)
        t0 = time.thread_time()  # what a worker and the pipe do with the row, as in run_pool
        row = pickle.loads(pickle.dumps(stored_form(row), pickle.HIGHEST_PROTOCOL))
        found.seconds["row to the parent"] = (found.seconds.get("row to the parent", 0.0)
                                              + time.thread_time() - t0)
        return row

    monkeypatch.setattr(pool, "play_task", play_task)
    for name in ("claim_many", "add_matches"):  # what claim and add_match call too
        monkeypatch.setattr(Store, name, found.wrap(f"store {name}", getattr(Store, name)))
    return found


def test_cpu_share_of_the_strategies(benchmark, tmp_path, counters):
    """Where the default tournament's CPU time goes, played serially in this process."""

    def run():
        with Store(tmp_path / f"share-{time.monotonic_ns()}.sqlite") as store:
            t0 = time.thread_time()
            result = runner.run_tournament(store, DEFAULT, executor="serial")
            t1 = time.thread_time()
            run_summary(store, result.run.id)
            t2 = time.thread_time()
        return t1 - t0, t2 - t1

    played, summary_s = benchmark.pedantic(run, rounds=1, iterations=1)
    info = benchmark.extra_info
    raw = _cpu_parts(counters.seconds, played + summary_s, summary_s)
    info["cpu_s"] = {k: round(v, 3) for k, v in raw.items()}
    info["share_pct"] = _shares(raw)
    info["outside_steps_pct"] = _outside(raw)["steps"]
    info["outside_pct"] = _outside(raw)
    # The counters cost CPU of their own (two clock reads a call, each a system call), a
    # tournament does not: without it, the shares of a tournament played as it is played.
    inside, outside = counters_cost()
    info["counters_ns_a_call"] = {"inside": round(1e9 * inside), "outside": round(1e9 * outside)}
    info["counted_calls"] = dict(counters.calls)
    net = _cpu_parts(counters.seconds, played + summary_s, summary_s, counters.calls,
                     inside, outside)
    info["share_pct_less_counters"] = _shares(net)
    info["outside_pct_less_counters"] = _outside(net)
    # what a worker process does (on --jobs N): its matches and their rows, not the
    # parent's store, summary and set-up
    info["outside_pct_of_workers_less_counters"] = _outside(
        {k: v for k, v in net.items() if k not in PARENT_PARTS})
    info["target_outside_steps_pct"] = 15


PARENT_PARTS = ("store", "summary", "run set-up and the rest")
"""The parts the parent process does on ``--jobs N``."""


def _shares(parts: dict[str, float]) -> dict[str, float]:
    """Each part's percentage of their sum."""
    total = sum(parts.values())
    return {k: round(100 * v / total, 1) for k, v in parts.items()}


def _outside(parts: dict[str, float]) -> dict[str, float]:
    """The percentage of the CPU outside the strategies' steps; outside all the strategies'
    own code (their making and start too); and outside what the seats time as theirs (the
    reading of each answer too: the strategy's objects' code runs there, under its limit)."""
    total = sum(parts.values())
    steps = parts["strategy steps"]
    own = steps + parts["strategy makings and starts"]
    return {"steps": round(100 * (1 - steps / total), 1),
            "strategies' own code": round(100 * (1 - own / total), 1),
            "charged to strategies": round(
                100 * (1 - (own + parts["reading their answers"]) / total), 1)}


def _cpu_parts(seconds: dict[str, float], total: float, summary_s: float,
               calls: dict[str, int] | None = None, inside: float = 0.0,
               outside: float = 0.0) -> dict[str, float]:
    """The run's CPU seconds by part; with ``calls``, less what the counters' own calls cost
    (``inside`` each in what it counts, ``outside`` in what holds it: a match, else the run)."""
    n = calls or {}
    own = {kind: seconds.get(kind, 0.0) - n.get(kind, 0) * inside
           for kind in ("step", "start", "answer", "match", "store claim_many",
                        "store add_matches")}
    # a match's time holds the whole cost of the counted calls inside it
    held = (n.get("step", 0) + n.get("start", 0) + n.get("answer", 0)) * (inside + outside)
    parts = {"strategy steps": own["step"], "strategy makings and starts": own["start"],
             "reading their answers": own["answer"],
             "engine, seats, record": own["match"] - own["step"] - own["answer"] - own["start"]
             - held,
             "row to the parent": seconds["row to the parent"],
             "store": own["store claim_many"] + own["store add_matches"], "summary": summary_s}
    spent = sum(n.get(kind, 0) for kind in own) * (inside + outside)
    parts["run set-up and the rest"] = total - spent - sum(parts.values())
    return parts
