"""Playing matches: one in this process (``play_task``), or each in a worker process that a
strategy cannot take down with it (``run_pool``, ``play_contained``), its row handed back.

Nothing here touches a database: ``tournament play`` loads this, not the store."""

from __future__ import annotations

import contextlib
import itertools
import multiprocessing as mp
import os
import signal
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Any

from tournament.choices import MATCH_BUDGET
from tournament.game.record import forfeit
from tournament.game.team import Team
from tournament.play import cgroups
from tournament.play.sandbox import die_with_parent, hide
from tournament.play.seats import DEFAULT_MEMORY_LIMIT, TEAM_CODES, set_heartbeat
from tournament.plugins.manager import resolve_arena, shared_strategy_registry

WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""Each worker is one match at a time on one core: no nested BLAS threads."""


def _planning_summary(record: Any, believed: Iterable[str] = ("defender", "attacker")
                      ) -> dict[str, dict[str, list[float]]]:
    """Each team's planning time per step as the engine measured it, with the LP build and
    solve times and sizes its figures report where the team's strategy is the tool's own
    (``believed``): another's figures are its word, kept with its steps, never shown as
    timing beside the engine's."""
    out = {}
    for team in ("defender", "attacker"):
        figures = record.figures.get(team, []) if team in believed else []
        entry: dict[str, list[float]] = {"time": list(record.planning_time.get(team, []))}
        for key in ("build_s", "solve_s", "variables", "constraints"):
            values = [f[key] for f in figures if isinstance(f.get(key), (int, float))]
            if values:
                entry[key] = values
        out[team] = entry
    return out


def play_task(task: dict[str, Any]) -> dict[str, Any]:
    """Play one match of a tournament and return its database row (never raises)."""
    # here: a worker forked for ``tournament play`` loads the engines while its parent
    # loads what shows the match
    from tournament.play.engines import play

    t0 = time.perf_counter()
    base = {k: task[k] for k in ("arena", "defender", "attacker", "seed_index", "seed")}
    for path in task.get("hidden", ()):  # on a Dask worker: what its sandboxes must not see
        hide(path)
    try:
        strategies = shared_strategy_registry()
        arena = resolve_arena(task["arena"], task["rules"])
        defender = strategies.recipe(task["defender"], Team.DEFENDER)
        attacker = strategies.recipe(task["attacker"], Team.ATTACKER)
        isolation = task.get("isolation", "none")
        if isolation == "none" and threading.current_thread() is not threading.main_thread():
            # A worker thread (Dask) can neither interrupt a step nor outlive a strategy
            # that ends its process: there, strategies play in processes of their own.
            isolation = "process"
        record = play(arena, defender, attacker, task["seed"], task.get("engine"),
                      time_limit=task["time_limit"], max_steps=task["max_steps"],
                      isolation=isolation,
                      memory_limit=task.get("memory_limit", DEFAULT_MEMORY_LIMIT),
                      match_budget=task.get("match_budget", MATCH_BUDGET))
    except Exception as exc:  # a match that cannot even start: an error row
        message = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
        return error_row(task, "error", message, time.perf_counter() - t0)
    data = record.to_dict()
    out = data["outcome"]  # the record's own: its outcome is computed once
    return {
        **base,
        "status": record.status, "end_reason": record.end, "at_fault": record.at_fault,
        "message": record.message, "steps": record.steps, "infiltrations": out["infiltrations"],
        "interceptions": out["interceptions"], "active": out["active_attackers"],
        "wall_s": time.perf_counter() - t0, "outcome": out,
        "planning": _planning_summary(record, [team.value for team, recipe in (
            (Team.DEFENDER, defender), (Team.ATTACKER, attacker)) if recipe.builtin]),
        "record": data,
    }


def error_row(task: dict[str, Any], status: str, message: str, wall_s: float = 0.0,
              at_fault: str | None = None) -> dict[str, Any]:
    """The row of a match that produced no record (it could not start, or a strategy played
    in the worker ended or hung it). With a team at fault, its attackers are scored by the
    forfeit rule (``tournament.game.record.FORFEIT_RULE``); with none, the row is the tool's own
    failure, which no table scores."""
    active = 0
    if at_fault is not None:
        try:
            active = resolve_arena(task["arena"], task["rules"]).attackers.count
        except Exception:  # the arena itself failed: nothing to score
            active = 0
    infiltrations, interceptions, active = forfeit(at_fault, 0, 0, active)
    return {k: task[k] for k in ("arena", "defender", "attacker", "seed_index", "seed")} | {
        "status": status, "end_reason": status, "at_fault": at_fault, "message": message,
        "steps": 0, "infiltrations": infiltrations, "interceptions": interceptions,
        "active": active, "wall_s": wall_s, "outcome": {}, "planning": {}, "record": None,
    }


WORKER_RETRIES = 2
"""Times a match is played again after its worker died with no strategy at fault (the
tool's own failure); after that it is stored as ``worker_crash``, which no table scores."""


# -- executors -------------------------------------------------------------------------------

Done = Callable[[dict[str, Any], dict[str, Any]], None]


def run_serial(tasks: Iterable[dict[str, Any]], done: Done) -> None:
    """Play the matches one after the other in this process."""
    for task in tasks:
        done(task, play_task(task))


def _worker_main(conn, beat, prepare=None, parent=None) -> None:  # pragma: no cover - worker
    # Ctrl-C and SIGTERM are the parent's to handle: it stops the workers, which print nothing
    # (and a SIGTERM sent to a worker ends it, as multiprocessing expects).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if parent is not None:
        # It holds its own copy of the parent's end of the pipe: no end of file comes when
        # the parent is killed, and it would wait (or play) for ever, its sandboxes with it.
        die_with_parent()
        if os.getppid() != parent:  # gone before that took hold
            os._exit(0)
    os.dup2(2, 1)  # what a strategy prints never reaches the tool's own output (--json)
    set_heartbeat(beat)
    while True:
        while parent is not None and not conn.poll(1.0):
            if os.getppid() != parent:  # where the parent's death sends no signal
                return
        task = conn.recv()
        if task is None:
            break
        row = play_task(task)
        conn.send(row if prepare is None else prepare(row))


WATCHDOG_GRACE = 1.0
"""Seconds past a step's time limit before the watchdog kills the worker the step is stuck in
(a strategy in C code, or one that blocks SIGALRM)."""


@dataclass
class _Worker:
    process: Any
    conn: Any
    beat: Any
    task: dict[str, Any] | None = None
    started: float = 0.0

    def stuck(self) -> Team | None:
        """The team whose call has run past its time limit and the grace, if any."""
        limit = (self.task or {}).get("time_limit")
        code = int(self.beat[0])
        if limit is None or not code:
            return None
        if time.monotonic() - self.beat[1] > limit + WATCHDOG_GRACE:
            return _TEAMS[code]
        return None


_TEAMS = {code: team for team, code in TEAM_CODES.items()}


def run_pool(tasks: Iterable[dict[str, Any]], done: Done, jobs: int,
             match_timeout: float | None = None,
             prepare: Callable[[dict[str, Any]], dict[str, Any]] | None = None,
             meanwhile: Callable[[], object] | None = None,
             tick: Callable[[], object] | None = None) -> None:
    """Play the matches on ``jobs`` worker processes, one match per worker at a time; each
    worker is given its next match before the last one's row is handed to ``done``, and
    ``prepare`` (a module-level function), if given, turns each row into what ``done`` takes
    in the worker (``store.stored_form``: the parent then only inserts it); ``meanwhile``,
    if given, is called once the first matches are handed out, while they are played;
    ``tick``, if given, every quarter of a second or so while they are played.

    A worker that dies costs only its match, stored with the team whose strategy was running
    (``crash``) or as a ``worker_crash``, and is replaced; so is one stuck in a strategy's
    call past the time limit (``timeout``, found by its heartbeat), or whose match runs past
    ``match_timeout`` seconds.
    """
    _Pool(tasks, done, jobs, match_timeout, prepare).run(meanwhile, tick)


class _Pool:
    """``run_pool``'s workers: started, fed a match at a time, watched, replaced, stopped."""

    def __init__(self, tasks: Iterable[dict[str, Any]], done: Done, jobs: int,
                 match_timeout: float | None,
                 prepare: Callable[[dict[str, Any]], dict[str, Any]] | None) -> None:
        # Forked workers start at once with the parent's imports and arena caches; where fork
        # is unavailable, spawned ones import everything anew.
        self.ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
        self.source = iter(tasks)  # taken one at a time, as workers free up (claims then)
        self.pending = deque(itertools.islice(self.source, max(1, jobs)))
        self.done, self.jobs = done, jobs
        self.match_timeout, self.prepare = match_timeout, prepare
        self.workers: list[_Worker] = []
        self.retries: dict[int, int] = {}

    def run(self, meanwhile: Callable[[], object] | None = None,
            tick: Callable[[], object] | None = None) -> None:
        """Play every match, calling ``meanwhile`` once the first are handed out and ``tick``
        after each wait for the workers; the workers are stopped however this ends."""
        saved = {k: os.environ.get(k) for k in WORKER_ENV}
        os.environ.update(WORKER_ENV)
        try:
            self.workers = [self.spawn() for _ in range(max(1, min(self.jobs,
                                                                    len(self.pending))))]
            if meanwhile is not None:
                for w in self.workers:
                    self.dispatch(w)
                meanwhile()
            while self.step():
                if tick is not None:
                    tick()
        finally:
            self.stop()
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value

    def spawn(self) -> _Worker:
        """A new worker, waiting for its first match."""
        parent, child = self.ctx.Pipe()
        beat = self.ctx.RawArray("d", 2)
        process = self.ctx.Process(target=_worker_main,  # type: ignore[attr-defined]
                                   args=(child, beat, self.prepare, os.getpid()),
                                   daemon=True)
        process.start()
        child.close()
        return _Worker(process, parent, beat)

    def dispatch(self, w: _Worker) -> None:
        """Give an idle worker the next match, if one is left."""
        if not self.pending:
            self.pending.extend(itertools.islice(self.source, 1))
        if self.pending:
            w.task = self.pending.popleft()
            w.started = time.monotonic()
            w.beat[0] = 0
            # one that died while idle: ``watch`` finds it, and the match plays again
            with contextlib.suppress(OSError):
                w.conn.send(w.task)

    def replace(self, i: int, w: _Worker, row: dict[str, Any]) -> None:
        """Kill worker ``i``, store ``row`` for its match and start another worker."""
        w.process.kill()
        w.process.join()
        cgroups.sweep()  # a child it left frozen between its calls dies only once thawed
        task, w.task = w.task, None
        assert task is not None  # a worker replaced is one that was playing
        self.done(task, row)
        self.workers[i] = self.spawn()

    def step(self) -> bool:
        """Feed idle workers, wait a little for any to answer or die, and deal with each;
        False when nothing is left to play."""
        for w in self.workers:
            if w.task is None:
                self.dispatch(w)
        busy = [w for w in self.workers if w.task is not None]
        if not busy:  # every worker idle after asking for more: nothing is left
            return False
        ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=0.25)
        for i, w in enumerate(self.workers):
            if w.task is not None and not (w.conn in ready and self.received(w)):
                self.watch(i, w, w.process.sentinel in ready)
        return True

    def received(self, w: _Worker) -> bool:
        """Hand the worker's row to ``done`` (the worker is given its next match first);
        False if it sent none (it died)."""
        try:
            row = w.conn.recv()
        except (EOFError, OSError):
            row = None
        if row is None:
            return False
        task, w.task = w.task, None
        assert task is not None
        self.dispatch(w)  # it plays on while this row is stored
        self.done(task, row)
        if not self.pending:  # the next match claimed while the workers play
            self.pending.extend(itertools.islice(self.source, 1))
        return True

    def watch(self, i: int, w: _Worker, ended: bool) -> None:
        """Replace a worker that died, is stuck in a strategy's call or ran out of time."""
        task = w.task
        assert task is not None
        if ended or not w.process.is_alive():
            self.died(i, w, task)
        elif (team := w.stuck()) is not None:
            self.replace(i, w, error_row(
                task, "timeout", f"{team.value} exceeded the time limit of "
                f"{task['time_limit']} s where it could not be interrupted (its "
                "worker was killed)", task["time_limit"], at_fault=team.value))
        elif self.match_timeout and time.monotonic() - w.started > self.match_timeout:
            self.replace(i, w, error_row(
                task, "worker_timeout", f"the match ran past {self.match_timeout:.0f} s "
                "and its worker was stopped", self.match_timeout))

    def died(self, i: int, w: _Worker, task: dict[str, Any]) -> None:
        """A dead worker's match: the fault of the team whose strategy was running, else
        played again (up to ``WORKER_RETRIES`` times), else a ``worker_crash``."""
        w.process.join(timeout=5.0)
        code, team = w.process.exitcode, _TEAMS.get(int(w.beat[0]))
        if team is not None:
            self.replace(i, w, error_row(task, "crash", f"{team.value}'s strategy ended its "
                                         f"worker process (exit code {code})",
                                         at_fault=team.value))
        elif self.retries.get(id(task), 0) < WORKER_RETRIES:
            self.retries[id(task)] = self.retries.get(id(task), 0) + 1
            self.pending.appendleft(task)
            w.task = None
            w.process.kill()
            w.process.join()
            cgroups.sweep()
            self.workers[i] = self.spawn()
        else:
            self.replace(i, w, error_row(task, "worker_crash", f"the worker process died "
                                         f"(exit code {code}) while playing this match, "
                                         f"{WORKER_RETRIES + 1} times"))

    def stop(self) -> None:
        """Stop every worker: idle ones asked to end, those mid-match killed."""
        for w in self.workers:
            if w.process.is_alive() and w.task is None:
                with contextlib.suppress(OSError):  # it died meanwhile
                    w.conn.send(None)
        for w in self.workers:
            if w.task is not None:  # interrupted mid-match: no need to wait for it
                w.process.kill()
            w.process.join(timeout=2.0)
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
        cgroups.sweep()  # what the workers killed mid-match left frozen: thawed, it dies


def default_match_timeout(time_limit: float | None, max_steps: int | None) -> float | None:
    """Wall time after which a whole match is given up (two full step limits a step)."""
    return None if time_limit is None else 2 * (max_steps or 200) * time_limit + 60


def play_contained(task: dict[str, Any], meanwhile: Callable[[], object] | None = None
                   ) -> dict[str, Any]:
    """Play one match in a worker process of its own: whatever its strategies do (end or
    kill the process, hang in C code), the caller gets the match's row. ``meanwhile`` is
    called here while the match is played."""
    rows: list[dict[str, Any]] = []
    run_pool([task], lambda _, row: rows.append(row), 1,
             default_match_timeout(task["time_limit"], task["max_steps"]), meanwhile=meanwhile)
    return rows[0]
