"""Running a tournament: every match of a configuration, on a serial, process-pool or Dask
executor, each stored as it finishes; a rerun plays only the matches not yet stored."""

from __future__ import annotations

import hashlib
import itertools
import random
import signal
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from tournament.choices import status_kind
from tournament.digests import code_stamp
from tournament.errors import EntryError, SpecError, TournamentError
from tournament.game.arena import ALL_PAIRS_LIMIT
from tournament.game.team import Team
from tournament.play.engines import ENGINES  # noqa: F401 - forked pool workers inherit them
from tournament.play.loop import versions
from tournament.play.sandbox import HIDDEN, hide, level_of, refusal
from tournament.play.seats import probe
from tournament.plugins.manager import (
    DEFAULT_PLUGINS,
    resolve_arena,
    shared_arena_registry,
    shared_strategy_registry,
)
from tournament.runs.config import TournamentConfig
from tournament.runs.identity import Identities, files_in
from tournament.runs.pool import (
    WORKER_ENV,
    Done,
    default_match_timeout,
    error_row,
    play_task,
    run_pool,
    run_serial,
)
from tournament.runs.store import Run, Store, stored_form
from tournament.runs.writes import MatchWriter, claimed
from tournament.variant import parse_variant


def derive_seed(tournament_seed: int, arena: str, defender: str, attacker: str,
                index: int, pairing: str = "seed") -> int:
    """A match's seed from the tournament seed and the match's identity alone, so results do
    not depend on the order matches run in or on which executor runs them. ``seed``: one
    seed per arena and seed index, shared by every pairing; ``match``: one per pairing."""
    if pairing == "seed":
        text = f"{tournament_seed}|{arena}|{index}"
    else:
        text = f"{tournament_seed}|{arena}|{defender}|{attacker}|{index}"
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little") >> 1


def match_keys(config: TournamentConfig) -> list[tuple[str, str, str, int]]:
    """The identity (arena, defender, attacker, seed index) of every match of a configuration:
    a small tuple each, so a run of a million matches holds a few tens of MB of them."""
    return [(arena, defender, attacker, index) for arena in config.arenas
            for defender in config.defenders for attacker in config.attackers
            for index in range(config.seeds)]


def match_task(config: TournamentConfig, key: tuple[str, str, str, int]) -> dict[str, Any]:
    """The picklable task of one match, made when it is about to be played."""
    arena, defender, attacker, index = key
    return {
        "arena": arena, "defender": defender, "attacker": attacker, "seed_index": index,
        "seed": derive_seed(config.seed, arena, defender, attacker, index, config.pairing),
        "time_limit": config.time_limit, "max_steps": config.max_steps,
        "rules": dict(config.rules), "engine": config.engine,
        "isolation": config.isolation, "memory_limit": config.memory_limit,
        "match_budget": config.match_budget,
    }


def match_tasks(config: TournamentConfig) -> list[dict[str, Any]]:
    """Every match of a configuration, as picklable task dicts."""
    return [match_task(config, key) for key in match_keys(config)]


def task_key(task: dict[str, Any]) -> tuple[str, str, str, int]:
    """The identity of a match within its run."""
    return task["arena"], task["defender"], task["attacker"], task["seed_index"]


DASK_WINDOW = 64
"""Matches a Dask run keeps submitted at least (at least 4 per worker thread): the scheduler
holds these, not the whole run, whose matches are claimed as they are submitted."""


def play_stored(task: dict[str, Any]) -> dict[str, Any]:
    """``play_task``'s row in ``store.stored_form``: what a Dask worker sends back."""
    return stored_form(play_task(task))


DASK_MISSING = "--dask needs Dask: pip install 'roboflag-tournament[dask]'"
"""The refusal of ``--dask`` where Dask is not installed."""


def require_dask() -> None:
    """Raise ``DASK_MISSING`` unless Dask's distributed scheduler can be imported (checked
    before a run's database is made, so that a refused run leaves no file)."""
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        raise TournamentError(DASK_MISSING)


def local_cluster(jobs: int) -> Any:
    """A Dask LocalCluster of ``jobs`` single-threaded worker processes that leave a Ctrl-C
    to this process, which closes them: they start with SIGINT ignored (inherited), and their
    logs stay quiet, so an interrupted run ends with one line. Its scheduler's web server
    listens on this machine only, on a free port (two clusters at once do not contend for
    Dask's default one)."""
    import logging

    from dask.distributed import LocalCluster

    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return LocalCluster(n_workers=max(1, jobs), threads_per_worker=1, processes=True,
                            dashboard_address="127.0.0.1:0", env=dict(WORKER_ENV),
                            silence_logs=logging.CRITICAL)
    finally:
        if main:  # a handler set from C reads as None: the default then
            signal.signal(signal.SIGINT, signal.default_int_handler if previous is None
                          else previous)


DASK_TICK = 0.05
"""Seconds between looks at the Dask futures while none has finished (``tick`` then)."""


def run_dask(tasks: Iterable[dict[str, Any]], done: Done, address: str, jobs: int,
             play: Callable[[dict[str, Any]], dict[str, Any]] = play_task,
             tick: Callable[[], object] | None = None) -> None:
    """Play the matches on Dask (each with ``play``, a module-level function): ``local``
    starts a LocalCluster of ``jobs`` single-threaded worker processes, anything else is the
    address of a running scheduler; ``tick``, if given, is called while none finishes."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise TournamentError(DASK_MISSING) from None
    source = iter(tasks)  # taken (and claimed) as matches finish: a bounded window in flight
    cluster = None
    try:
        if address == "local":
            cluster = local_cluster(jobs)
            client = Client(cluster)
        else:
            if "://" not in address and ":" not in address:
                raise TournamentError(f"--dask {address}: give local, or a scheduler's address "
                                      "(tcp://HOST:PORT)")
            try:
                client = Client(address, timeout="10s")
            except (OSError, ValueError, TypeError) as exc:
                raise TournamentError(f"--dask {address}: cannot reach the scheduler: {exc}"
                                      ) from None
        with client:
            window = max(DASK_WINDOW, 4 * sum(client.nthreads().values()))
            hidden = sorted(HIDDEN)  # a worker is no fork of this process: it is told them
            futures = {client.submit(play, {**t, "hidden": hidden}, pure=False): t
                       for t in itertools.islice(source, window)}
            flow = as_completed(list(futures))
            while not flow.is_empty():
                finished = flow.next_batch(block=False)
                if not finished:
                    if tick is not None:
                        tick()
                    time.sleep(DASK_TICK)
                for future in finished:
                    for t in itertools.islice(source, 1):  # the next, before this is stored
                        ahead = client.submit(play, {**t, "hidden": hidden}, pure=False)
                        futures[ahead] = t
                        flow.add(ahead)
                    task = futures.pop(future)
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
    """Matches the tool failed to play (``error``, ``worker_crash``, ``worker_timeout``:
    played again when the run is resumed)."""
    wall_s: float
    reused: int = 0
    """Matches not played but copied from another run's match of the same identity."""
    faults: int = 0
    """Matches a strategy's fault ended (scored by the forfeit rule)."""
    changed: list[tuple[str, str]] = field(default_factory=list)
    """Pairings (defender, attacker) whose stored matches in the run were played by other
    code or settings than would play them now (``changed_pairings``)."""


def check_config(config: TournamentConfig, *, sized: bool = True,
                 spellings: bool = True) -> None:
    """Check every strategy spec and load every arena once, so a bad spec fails before any
    match; each strategy is made once where it will play (an isolated one in a throwaway
    process), and one that reads the enemy's script must be granted the oracle. ``sized``:
    refuse more matches than a run may play in full (a league plays only some).
    ``spellings`` off: a variant listed twice under two spellings passes (a stored run's
    configuration, made before that was refused, is finished as it is)."""
    strategies = shared_strategy_registry()
    if sized:
        config.check_size()
    if why := refusal(config.isolation):
        raise EntryError("isolation", why)
    for key in ("arenas", "defenders", "attackers"):  # a twice-listed one would never finish
        entries = getattr(config, key)
        if len(set(entries)) != len(entries):
            dup = next(e for e in entries if entries.count(e) > 1)
            raise EntryError(key, f"{dup!r} is listed twice")
    matches = []
    for spec in config.arenas:
        try:
            arena = resolve_arena(spec, config.rules)
        except TournamentError as exc:  # an unknown name, or a broken arena file
            raise EntryError("arenas", str(exc)) from None
        if arena.n_sectors <= ALL_PAIRS_LIMIT:  # computed once here, inherited by forked workers
            arena.distance_matrix, arena.defender_distance_matrix  # noqa: B018
        matches.append((arena, config.max_steps or arena.max_steps))
    for team, specs in ((Team.DEFENDER, config.defenders), (Team.ATTACKER, config.attackers)):
        made: dict[str, str] = {}
        for spec in specs:
            try:
                variant = strategies.canonical(spec, team)
                same = made.setdefault(variant, spec)
                fault = (f"{spec!r} and {same!r} are one variant ({variant!r}, its defaults "
                         "left out): list it once" if same != spec and spellings else
                         probe(strategies.recipe(spec, team), config.isolation, matches,
                               team=team))
            except SpecError as exc:
                fault = str(exc)
            if fault:
                raise EntryError(f"{team.value}s", fault)


def open_run(store: Store, config: TournamentConfig, resume: str | None = None
             ) -> tuple[Run, TournamentConfig]:
    """The run to play into: resumed by name, or new. No sandbox started from here on sees
    the run's database."""
    hide(store.path)
    if resume is not None:
        run = store.run(resume)
        return run, TournamentConfig.from_dict(run.config, name=run.name)
    found = store.find_run(config.run_name)
    if found is None:  # made here, or by another process between the look and the insert
        found = store.create_run(config.run_name, config.to_dict(),
                                 {**versions(), "sandbox": level_of(config.isolation)},
                                 config.total)
        if found.stored == 0 and (stamp := stamp_of(config)):
            store.keep_stamp(found.id, stamp)
    if found.config != config.to_dict():
        raise TournamentError(
            f"{store.path}: run {config.run_name!r} exists with another configuration; "
            "give --name for a new run, or --resume it as it was"
        )
    return found, config


def stamp_of(config: TournamentConfig) -> str | None:
    """``code_stamp`` where every strategy and arena of a configuration is the tool's own
    (no plugin's code or arena, no user code or file a parameter names: then its matches
    rest on nothing else), else None."""
    strategies, arenas = shared_strategy_registry(), shared_arena_registry()
    try:
        for team, specs in ((Team.DEFENDER, config.defenders),
                            (Team.ATTACKER, config.attackers)):
            for spec in specs:
                if not strategies.recipe(spec, team).builtin or files_in(
                        parse_variant(spec).params):
                    return None
    except SpecError:  # refused later, by the configuration's check, with its key
        return None
    own = all(spec in arenas and arenas.entry(spec).plugin in DEFAULT_PLUGINS
              for spec in config.arenas)
    return code_stamp() if own else None


Before = tuple[str | None, int, int]
"""A run's stamp as a play into it began (``Store.stamp``), its matches then, and how many
this store had inserted into it by then."""


def stamp_before(store: Store, run: Run) -> Before:
    """``Before`` of a play into ``run`` about to begin."""
    return store.stamp(run.id), store.mark(run.id)[0], store.inserted.get(run.id, 0)


def restamp(store: Store, run: Run, config: TournamentConfig, before: Before) -> None:
    """After a play into the run: keep its stamp where it held one as the play began, this
    code's is the same, and every match stored since is this store's (no other process, of
    other code perhaps, wrote into it meanwhile); else drop it (its matches are then
    checked one by one)."""
    stamp, count, inserted = before
    own = store.inserted.get(run.id, 0) - inserted
    if stamp is not None and stamp == stamp_of(config) and store.mark(run.id)[0] == count + own:
        store.keep_stamp(run.id, stamp)
    else:
        store.forget_stamp(run.id)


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
    checked: bool = False,
) -> RunResult:
    """Play every match of ``config`` not yet stored, storing each as it finishes.
    ``checked``: the caller has passed ``config`` through ``check_config`` already."""
    hide(store.path)  # no sandbox started from here on sees the results database
    if resume is not None:
        run, config = open_run(store, config, resume)
        check_config(config, spellings=False)
    else:  # a run is registered only once its configuration is known to be valid
        if not checked:
            check_config(config)
        run, config = open_run(store, config)
    before = stamp_before(store, run)
    try:
        store.hold_run(run.id)  # delete refuses it from now on, not only while a match is
        # claimed: the claims are released however the play ends
        return _play_run(store, run, config, executor=executor, jobs=jobs, dask=dask,
                         on_match=on_match, on_start=on_start, match_timeout=match_timeout)
    finally:
        restamp(store, run, config, before)
        store.release_claims()


def _play_run(store: Store, run: Run, config: TournamentConfig, *, executor: str, jobs: int,
              dask: str | None, on_match: Callable[[dict[str, Any], dict[str, Any]], None] | None,
              on_start: Callable[[int, int], None] | None, match_timeout: float | None
              ) -> RunResult:
    """``run_tournament``'s play of an opened run, which this process holds."""
    keys = match_keys(config)
    todo, identities, reused = _to_play(store, run, config, keys)
    changed = changed_pairings(store, run, config, identities) if len(todo) < len(keys) else []
    if on_start is not None:
        on_start(len(keys), len(keys) - len(todo))
    counts = {"played": 0, "fault": 0, "error": 0}

    tasks = (identified_task(config, key, identities)
             for key in claimed(store, run.id, todo, lambda key: key))  # else stored or elsewhere
    writer = MatchWriter(store, run.id)

    def done(task: dict[str, Any], row: dict[str, Any]) -> None:
        writer.add({**row, "identity": task.get("identity")})
        counts["played"] += 1
        if (kind := status_kind(row["status"])) != "normal":
            counts[kind] += 1
        if on_match is not None:
            on_match(task, row)

    if match_timeout is None:
        match_timeout = default_match_timeout(config.time_limit, config.max_steps)
    t0 = time.perf_counter()
    if todo:
        with writer:
            _execute(tasks, done, executor=executor, jobs=jobs, dask=dask,
                     match_timeout=match_timeout, tick=writer.due)
    if store.summary_key(run.id)[0] >= len(keys):
        store.finish_run(run.id)
    return RunResult(store.run(run.id), counts["played"], len(keys) - counts["played"],
                     counts["error"], time.perf_counter() - t0, reused, counts["fault"], changed)


def changed_pairings(store: Store, run: Run, config: TournamentConfig,
                     identities: Identities) -> list[tuple[str, str]]:
    """The run's pairings (defender, attacker) whose stored matches were played by other code
    or settings than would play them now: a strategy's code, the tool's version or an arena
    changed since. One stored match of each pairing on each arena is compared (a change of
    code changes every match of the pairing, an arena's every match on it). They stay as
    they were stored: the run is a record."""
    return sorted({(d, a) for _, d, a in changed_on_arenas(store, run, config, identities)})


def changed_on_arenas(store: Store, run: Run, config: TournamentConfig,
                      identities: Identities) -> set[tuple[str, str, str]]:
    """``changed_pairings`` arena by arena: (arena, defender, attacker)."""
    return {(arena, d, a) for arena, d, a, index, stored in store.pairing_samples(run.id)
            if d in config.defenders and a in config.attackers
            and arena in config.arenas and index < config.seeds
            and key_identity(config, (arena, d, a, index), identities) != stored}


def _to_play(store: Store, run: Run, config: TournamentConfig, keys: list[tuple[str, str, str, int]]
             ) -> tuple[list[tuple[str, str, str, int]], Identities, int]:
    """The run's matches not yet stored, less those copied from another run's match of the
    same identity, in the order they are played; the identities; how many were copied."""
    done_keys = store.done_keys(run.id)
    todo = [k for k in keys if k not in done_keys]
    del done_keys
    identities = config_identities(config)
    todo, reused = reuse_stored(store, run.id, config, todo, identities)
    # Heavy pairings spread through the run rather than bunched at its end: workers then finish
    # together. The order changes no result (each match's seed comes from its identity).
    # Each process running the run shuffles alike and claims its matches as it starts them.
    random.Random(config.digest).shuffle(todo)
    return todo, identities, reused


def _execute(tasks: Iterable[dict[str, Any]],
             done: Callable[[dict[str, Any], dict[str, Any]], None], *, executor: str,
             jobs: int, dask: str | None, match_timeout: float | None,
             tick: Callable[[], object] | None = None) -> None:
    """Play ``tasks`` where the run asks: on a Dask cluster, in this process, or on a pool
    (Dask and the pool call ``tick`` while their matches play)."""
    if dask is not None:
        run_dask(tasks, done, dask, jobs, play=play_stored, tick=tick)
    elif executor == "serial":
        run_serial(tasks, done)
    else:
        run_pool(tasks, done, jobs, match_timeout, prepare=stored_form, tick=tick)


# -- reuse of stored matches by identity -----------------------------------------------------

REUSE_BLOCK = 5000
"""Matches whose identities are computed and looked up at a time (memory stays flat)."""


def config_identities(config: TournamentConfig) -> Identities:
    """The identity maker of a configuration's matches (its arenas loaded, its strategies
    looked up)."""
    strategies = shared_strategy_registry()
    return Identities(config, strategies, lambda spec: resolve_arena(spec, config.rules))


def key_identity(config: TournamentConfig, key: tuple[str, str, str, int],
                 identities: Identities) -> str:
    """The identity of one match of a configuration."""
    arena, defender, attacker, index = key
    return identities.of(arena, defender, attacker,
                         derive_seed(config.seed, arena, defender, attacker, index,
                                     config.pairing))


def identified_task(config: TournamentConfig, key: tuple[str, str, str, int],
                    identities: Identities) -> dict[str, Any]:
    """``match_task`` with the match's identity, which is stored with its row."""
    return {**match_task(config, key), "identity": key_identity(config, key, identities)}


def reuse_stored(store: Store, run_id: int, config: TournamentConfig,
                 todo: list[tuple[str, str, str, int]], identities: Identities
                 ) -> tuple[list[tuple[str, str, str, int]], int]:
    """Copy into the run every match of ``todo`` that the database holds under the same
    identity (in any run); the matches left to play, and how many were copied."""
    left: list[tuple[str, str, str, int]] = []
    reused = 0
    for start in range(0, len(todo), REUSE_BLOCK):
        block = todo[start:start + REUSE_BLOCK]
        ids = [key_identity(config, key, identities) for key in block]
        stored = store.stored_identities(ids)
        copies = [(stored[i], key) for key, i in zip(block, ids, strict=True) if i in stored]
        left.extend(key for key, i in zip(block, ids, strict=True) if i not in stored)
        if copies:
            reused += store.reuse_matches(run_id, copies)
    return left, reused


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

