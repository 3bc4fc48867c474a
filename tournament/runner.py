"""Running a tournament: every match of a configuration, on a serial, process-pool or Dask
executor, each stored as it finishes; a rerun plays only the matches not yet stored."""

from __future__ import annotations

import dataclasses
import hashlib
import multiprocessing as mp
import os
import random
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Any

from tournament.arena import ALL_PAIRS_LIMIT, Arena, Rules
from tournament.config import TournamentConfig
from tournament.engine import versions
from tournament.engines import play
from tournament.errors import SpecError, TournamentError
from tournament.store import Run, Store
from tournament.strategy import Team

WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""Each worker is one match at a time on one core: no nested BLAS threads."""


def derive_seed(tournament_seed: int, arena: str, defender: str, attacker: str,
                index: int) -> int:
    """A match's seed from the tournament seed and the match's identity alone, so results do
    not depend on the order matches run in or on which executor runs them."""
    text = f"{tournament_seed}|{arena}|{defender}|{attacker}|{index}"
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little") >> 1


def match_tasks(config: TournamentConfig) -> list[dict[str, Any]]:
    """Every match of a configuration, as picklable task dicts."""
    tasks = []
    for arena in config.arenas:
        for defender in config.defenders:
            for attacker in config.attackers:
                for index in range(config.seeds):
                    tasks.append({
                        "arena": arena, "defender": defender, "attacker": attacker,
                        "seed_index": index,
                        "seed": derive_seed(config.seed, arena, defender, attacker, index),
                        "time_limit": config.time_limit, "max_steps": config.max_steps,
                        "rules": dict(config.rules), "engine": config.engine,
                    })
    return tasks


def task_key(task: dict[str, Any]) -> tuple[str, str, str, int]:
    """The identity of a match within its run."""
    return task["arena"], task["defender"], task["attacker"], task["seed_index"]


_CACHE: dict[str, Any] = {}


def _registries():
    if "strategies" not in _CACHE:
        from tournament.plugins import arena_registry, strategy_registry

        _CACHE["strategies"] = strategy_registry()
        _CACHE["arenas"] = arena_registry()
    return _CACHE["strategies"], _CACHE["arenas"]


def resolve_arena(spec: str, rules: dict[str, Any]) -> Arena:
    """The arena of a task, with the tournament's rule overrides applied."""
    _, arenas = _registries()
    key = ("arena", spec, tuple(sorted(rules.items())))
    if key not in _CACHE:
        arena = arenas.resolve(spec)
        if rules:
            arena = dataclasses.replace(arena, rules=Rules(**{**arena.rules.to_dict(), **rules}))
        _CACHE[key] = arena
    return _CACHE[key]


def _planning_summary(record: Any) -> dict[str, dict[str, list[float]]]:
    out = {}
    for team in ("defender", "attacker"):
        figures = record.figures.get(team, [])
        entry: dict[str, list[float]] = {"time": list(record.planning_time.get(team, []))}
        for key in ("build_s", "solve_s", "variables", "constraints"):
            values = [f[key] for f in figures if isinstance(f.get(key), (int, float))]
            if values:
                entry[key] = values
        out[team] = entry
    return out


def play_task(task: dict[str, Any]) -> dict[str, Any]:
    """Play one match of a tournament and return its database row (never raises)."""
    t0 = time.perf_counter()
    base = {k: task[k] for k in ("arena", "defender", "attacker", "seed_index", "seed")}
    try:
        strategies, _ = _registries()
        arena = resolve_arena(task["arena"], task["rules"])
        defender = strategies.create(task["defender"], Team.DEFENDER)
        attacker = strategies.create(task["attacker"], Team.ATTACKER)
        record = play(arena, defender, attacker, task["seed"], task.get("engine"),
                      time_limit=task["time_limit"], max_steps=task["max_steps"])
    except Exception as exc:  # a strategy that cannot even be made: an error row
        message = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
        return error_row(task, "error", message, time.perf_counter() - t0)
    out = record.outcome
    return {
        **base,
        "status": record.status, "end_reason": record.end, "at_fault": record.at_fault,
        "message": record.message, "steps": record.steps, "infiltrations": out.infiltrations,
        "interceptions": out.interceptions, "active": out.active_attackers,
        "wall_s": time.perf_counter() - t0, "outcome": out.to_dict(),
        "planning": _planning_summary(record), "record": record.to_dict(),
    }


def error_row(task: dict[str, Any], status: str, message: str, wall_s: float = 0.0
              ) -> dict[str, Any]:
    """The row of a match that produced no record (its worker died, or it could not start)."""
    return {k: task[k] for k in ("arena", "defender", "attacker", "seed_index", "seed")} | {
        "status": status, "end_reason": status, "at_fault": None, "message": message,
        "steps": 0, "infiltrations": 0, "interceptions": 0, "active": 0, "wall_s": wall_s,
        "outcome": {}, "planning": {}, "record": None,
    }


# -- executors -------------------------------------------------------------------------------

Done = Callable[[dict[str, Any], dict[str, Any]], None]


def run_serial(tasks: Iterable[dict[str, Any]], done: Done) -> None:
    """Play the matches one after the other in this process."""
    for task in tasks:
        done(task, play_task(task))


def _worker_main(conn) -> None:  # pragma: no cover - runs in the worker process
    while True:
        task = conn.recv()
        if task is None:
            break
        conn.send(play_task(task))


@dataclass
class _Worker:
    process: Any
    conn: Any
    task: dict[str, Any] | None = None
    started: float = 0.0


def run_pool(tasks: Iterable[dict[str, Any]], done: Done, jobs: int,
             match_timeout: float | None = None) -> None:
    """Play the matches on ``jobs`` worker processes, one match per worker at a time.

    A worker that dies (a strategy that kills its process) costs only its match, which is
    stored as an error, and is replaced; so is one whose match runs past ``match_timeout``
    seconds (a strategy stuck where the per-step time limit cannot interrupt it).
    """
    # Forked workers start at once with the parent's imports and arena caches; where fork is
    # unavailable, spawned ones import everything anew.
    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    pending = deque(tasks)
    saved = {k: os.environ.get(k) for k in WORKER_ENV}
    os.environ.update(WORKER_ENV)

    def spawn() -> _Worker:
        parent, child = ctx.Pipe()
        process = ctx.Process(target=_worker_main, args=(child,), daemon=True)
        process.start()
        child.close()
        return _Worker(process, parent)

    workers: list[_Worker] = []
    try:
        workers = [spawn() for _ in range(max(1, min(jobs, len(pending))))]
        while pending or any(w.task is not None for w in workers):
            for w in workers:
                if w.task is None and pending:
                    w.task = pending.popleft()
                    w.started = time.monotonic()
                    w.conn.send(w.task)
            busy = [w for w in workers if w.task is not None]
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy],
                         timeout=1.0)
            for i, w in enumerate(workers):
                if w.task is None:
                    continue
                if w.conn in ready:
                    try:
                        row = w.conn.recv()
                    except (EOFError, OSError):
                        row = None
                    if row is not None:
                        task, w.task = w.task, None
                        done(task, row)
                        continue
                if w.process.sentinel in ready or not w.process.is_alive():
                    w.process.join(timeout=5.0)
                    code = w.process.exitcode
                    task, w.task = w.task, None
                    done(task, error_row(task, "worker_crash",
                                         f"the worker process died (exit code {code}) "
                                         "while playing this match"))
                    workers[i] = spawn()
                elif match_timeout and time.monotonic() - w.started > match_timeout:
                    w.process.kill()
                    w.process.join()
                    task, w.task = w.task, None
                    done(task, error_row(task, "worker_timeout",
                                         f"the match ran past {match_timeout:.0f} s and its "
                                         "worker was stopped", match_timeout))
                    workers[i] = spawn()
    finally:
        for w in workers:
            try:
                if w.process.is_alive() and w.task is None:
                    w.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        for w in workers:
            w.process.join(timeout=2.0)
            if w.process.is_alive():
                w.process.kill()
                w.process.join()
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def run_dask(tasks: Iterable[dict[str, Any]], done: Done, address: str, jobs: int) -> None:
    """Play the matches on Dask: ``local`` starts a LocalCluster of ``jobs`` single-threaded
    worker processes, anything else is the address of a running scheduler."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise TournamentError(
            "--dask needs Dask: pip install 'roboflag-tournament[dask]'"
        ) from None
    tasks = list(tasks)
    cluster = None
    try:
        if address == "local":
            cluster = LocalCluster(n_workers=max(1, jobs), threads_per_worker=1, processes=True,
                                   dashboard_address=None, env=dict(WORKER_ENV))
            client = Client(cluster)
        else:
            try:
                client = Client(address, timeout="10s")
            except OSError as exc:
                raise TournamentError(f"--dask {address}: cannot reach the scheduler: {exc}"
                                      ) from None
        with client:
            futures = {client.submit(play_task, t, pure=False): t for t in tasks}
            for future in as_completed(futures):
                task = futures[future]
                try:
                    row = future.result()
                except Exception as exc:  # e.g. KilledWorker: the match killed its workers
                    row = error_row(task, "worker_crash", f"{type(exc).__name__}: {exc}")
                done(task, row)
    finally:
        if cluster is not None:
            cluster.close()


# -- the whole run ---------------------------------------------------------------------------


@dataclass
class RunResult:
    """What one invocation did."""

    run: Run
    played: int
    skipped: int
    errors: int
    wall_s: float


def check_config(config: TournamentConfig) -> None:
    """Make every strategy and load every arena once, so a bad spec fails before any match."""
    strategies, _ = _registries()
    for team, specs in ((Team.DEFENDER, config.defenders), (Team.ATTACKER, config.attackers)):
        for spec in specs:
            try:
                strategies.create(spec, team)
            except SpecError as exc:
                raise SpecError(f"{team.value}s: {exc}") from None
    for spec in config.arenas:
        try:
            arena = resolve_arena(spec, config.rules)
        except SpecError as exc:
            raise SpecError(f"arenas: {exc}") from None
        if arena.n_sectors <= ALL_PAIRS_LIMIT:  # computed once here, inherited by forked workers
            arena.distance_matrix, arena.defender_distance_matrix  # noqa: B018


def open_run(store: Store, config: TournamentConfig, resume: str | None = None
             ) -> tuple[Run, TournamentConfig]:
    """The run to play into: resumed by name, or new."""
    if resume is not None:
        run = store.run(resume)
        return run, TournamentConfig.from_dict(run.config, name=run.name)
    existing = store.find_run(config.run_name)
    if existing is not None:
        if existing.config != config.to_dict():
            raise TournamentError(
                f"{store.path}: run {config.run_name!r} exists with another configuration; "
                "give --name for a new run, or --resume it as it was"
            )
        return existing, config
    run = store.create_run(config.run_name, config.to_dict(), versions(), config.total)
    return run, config


def run_tournament(
    store: Store,
    config: TournamentConfig,
    *,
    executor: str = "pool",
    jobs: int = 1,
    dask: str | None = None,
    resume: str | None = None,
    on_match: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
    on_start: Callable[[int, int], None] | None = None,
    match_timeout: float | None = None,
) -> RunResult:
    """Play every match of ``config`` not yet stored, storing each as it finishes."""
    run, config = open_run(store, config, resume)
    check_config(config)
    tasks = match_tasks(config)
    done_keys = store.done_keys(run.id)
    todo = [t for t in tasks if task_key(t) not in done_keys]
    # Heavy pairings spread through the run rather than bunched at its end: workers then finish
    # together. The order changes no result (each match's seed comes from its identity).
    random.Random(config.digest).shuffle(todo)
    if on_start is not None:
        on_start(len(tasks), len(tasks) - len(todo))
    counts = {"played": 0, "errors": 0}

    def done(task: dict[str, Any], row: dict[str, Any]) -> None:
        store.add_match(run.id, row)
        counts["played"] += 1
        counts["errors"] += row["status"] != "normal"
        if on_match is not None:
            on_match(task, row)

    if match_timeout is None and config.time_limit is not None:
        steps = config.max_steps or 200
        match_timeout = 2 * steps * config.time_limit + 60
    t0 = time.perf_counter()
    if not todo:
        pass
    elif dask is not None:
        run_dask(todo, done, dask, jobs)
    elif executor == "serial" or jobs <= 1:
        run_serial(todo, done)
    else:
        run_pool(todo, done, jobs, match_timeout)
    if len(store.done_keys(run.id)) >= len(tasks):
        store.finish_run(run.id)
    return RunResult(store.run(run.id), counts["played"], len(tasks) - len(todo),
                     counts["errors"], time.perf_counter() - t0)


def comparable(row: dict[str, Any]) -> dict[str, Any]:
    """A stored match without what depends on the machine (times, versions): equal rows mean
    the same match was played."""
    out = {k: v for k, v in row.items() if k not in ("wall_s", "planning", "finished", "id")}
    record = out.get("record")
    if record:
        record = dict(record)
        for key in ("planning_time", "versions", "figures"):
            record.pop(key, None)
        record["outcome"] = {k: v for k, v in record["outcome"].items()
                             if not k.startswith("planning")}
        out["record"] = record
    out["outcome"] = {k: v for k, v in out.get("outcome", {}).items()
                      if not k.startswith("planning")}
    return out

