"""Playing matches: in any order alike, each in a worker a strategy cannot take down, a
stuck one stopped, the tool's own failure told from a strategy's."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from tests.conftest import ROOT
from tests.tournament.runs.test_runner import SMALL
from tournament.runs.config import TournamentConfig
from tournament.runs.pool import play_contained, play_task, run_pool
from tournament.runs.runner import comparable, match_tasks


def test_match_order_does_not_matter(tmp_path):
    tasks = match_tasks(SMALL)
    forward = [comparable(play_task(t)) for t in tasks]
    backward = [comparable(play_task(t)) for t in reversed(tasks)][::-1]
    assert forward == backward


def test_a_stuck_worker_is_stopped(tmp_path, test_plugins):
    tasks = match_tasks(TournamentConfig(defenders=("test-stuck", "greedy"),
                                         attackers=("drone",), arenas=("small",), seeds=1))
    out = {}
    t0 = time.monotonic()
    run_pool(tasks, lambda task, row: out.setdefault(task["defender"], row), jobs=2,
             match_timeout=3.0)
    assert time.monotonic() - t0 < 30
    assert out["test-stuck"]["status"] == "worker_timeout"
    assert out["greedy"]["status"] == "normal"


def test_a_contained_match_gives_its_row_whatever_its_strategy_does(test_plugins):
    base = {"arena": "small", "attacker": "drone", "seed_index": 0, "seed": 1,
            "time_limit": 10.0, "max_steps": None, "rules": {}, "engine": None}
    calls = []
    row = play_contained(base | {"defender": "greedy", "isolation": "auto"},
                         meanwhile=lambda: calls.append(True))
    assert row["status"] == "normal" and row["record"] is not None and calls == [True]
    # a strategy that ends the worker's process in the engine's own process (isolation
    # none): the caller still gets its match's row, the strategy at fault
    row = play_contained(base | {"defender": "test-crasher", "isolation": "none"})
    assert row["status"] == "crash" and row["at_fault"] == "defender"


def test_a_sandbox_that_cannot_start_a_child_is_the_tools_error_not_the_strategys(
        test_plugins, monkeypatch):
    from tournament.play import sandbox

    calls = []

    def broken(self, request):
        calls.append(request["label"])
        raise sandbox.SandboxError("no child today")

    monkeypatch.setattr(sandbox.Template, "start_child", broken)
    task = {"arena": "small", "defender": "test-raiser", "attacker": "drone", "seed_index": 0,
            "seed": 1, "time_limit": 10.0, "max_steps": None, "rules": {}, "engine": None,
            "isolation": "auto"}
    row = play_task(task)
    assert row["status"] == "error" and row["at_fault"] is None, row
    assert "could not start it: no child today" in row["message"]
    assert calls == ["test-raiser", "test-raiser"]  # tried twice


def _running(pid: int) -> bool:
    """Whether process ``pid`` is there and not a zombie."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rpartition(")")[2].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_end_with_a_run_killed_by_sigkill():
    """A run killed with SIGKILL left its workers, one mid-match and one waiting for its next,
    for ever (each holds its own copy of the parent's end of its pipe: no end of file)."""
    code = ("import multiprocessing, sys, time\n"
            "import tournament.runs.pool as pool\n"
            "def play(task):\n"
            "    if task['slow']:\n"
            "        time.sleep(120)\n"
            "    return {}\n"
            "def done(task, row):\n"
            "    print(*(p.pid for p in multiprocessing.active_children()), flush=True)\n"
            "pool.play_task = play\n"
            "pool.run_pool([{'slow': True}, {'slow': False}], done, 2)\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    run = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                           text=True)
    workers = [int(pid) for pid in run.stdout.readline().split()]
    assert len(workers) == 2
    run.kill()
    run.wait()
    run.stdout.close()
    deadline = time.monotonic() + 5.0
    while any(map(_running, workers)) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = [pid for pid in workers if _running(pid)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, "workers outlived their run"


def test_a_worker_that_died_while_idle_is_replaced_and_its_match_played():
    from tournament.runs.pool import _Pool

    tasks = match_tasks(SMALL)[:3]
    out = []
    pool = _Pool(tasks, lambda task, row: out.append(row["status"]), jobs=1,
                 match_timeout=None, prepare=None)
    pool.workers = [pool.spawn()]
    pool.workers[0].process.kill()  # killed between matches (the OOM killer, say)
    pool.workers[0].process.join()
    try:
        while pool.step():  # its match is sent to a closed pipe
            pass
    finally:
        pool.stop()
    assert out == ["normal"] * 3


def test_lp_times_in_the_planning_summary_are_the_tools_own_strategies_figures_only():
    """The engine's times for both teams; the LP build and solve times that figures report,
    for a team whose strategy is believed (the tool's own) only."""
    from types import SimpleNamespace

    from tournament.runs.pool import _planning_summary

    claim = {"build_s": 1e-9, "solve_s": 2e-9, "variables": 5000}
    record = SimpleNamespace(planning_time={"defender": [0.02], "attacker": [0.03]},
                             figures={"defender": [claim], "attacker": [claim]})
    summary = _planning_summary(record, ["attacker"])
    assert summary["defender"] == {"time": [0.02]}
    assert summary["attacker"] == {"time": [0.03], "build_s": [1e-9], "solve_s": [2e-9],
                                   "variables": [5000]}
