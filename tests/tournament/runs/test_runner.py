"""Tournament runs: seeds by identity, executors that agree, failures recorded, resume."""

from __future__ import annotations

import dataclasses
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tournament.errors import TournamentError
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import (
    comparable,
    derive_seed,
    match_tasks,
    run_tournament,
    task_key,
)
from tournament.runs.store import Store

ROOT = Path(__file__).resolve().parents[3]


SMALL = TournamentConfig(defenders=("greedy", "assign"), attackers=("drone", "random-walk"),
                         arenas=("small",), seeds=3, name="small-test")


def test_seeds_depend_only_on_the_tournament_seed_and_the_match():
    a = derive_seed(1, "small", "greedy", "drone", 0)
    assert a == derive_seed(1, "small", "greedy", "drone", 0)
    assert a != derive_seed(2, "small", "greedy", "drone", 0)
    assert a != derive_seed(1, "small", "greedy", "drone", 1)
    assert a != derive_seed(1, "thesis-300", "greedy", "drone", 0)
    # Seed pairing: every pairing plays a seed index from one match seed ...
    assert a == derive_seed(1, "small", "assign", "lp-attack", 0)
    # ... unless a seed per pairing is asked for (as runs stored before pairing existed).
    per_match = derive_seed(1, "small", "greedy", "drone", 0, "match")
    assert per_match != derive_seed(1, "small", "assign", "drone", 0, "match")
    tasks = match_tasks(SMALL)
    assert len(tasks) == SMALL.total == 12
    assert len({t["seed"] for t in tasks}) == 3  # one per seed index, shared by the pairings


def rows_by_key(store, run_id):
    return {task_key(m): comparable(m) for m in store.matches(run_id, records=True)}


def test_serial_pool_and_dask_give_identical_results(tmp_path):
    results = {}
    for executor in ("serial", "pool", "dask"):
        with Store(tmp_path / f"{executor}.sqlite") as store:
            kwargs = {"dask": "local"} if executor == "dask" else {}
            result = run_tournament(store, SMALL, executor=executor, jobs=2, **kwargs)
            assert result.played == 12 and result.errors == result.faults == 0
            results[executor] = rows_by_key(store, result.run.id)
    assert results["serial"] == results["pool"] == results["dask"]


def test_failing_strategies_lose_and_the_run_goes_on(tmp_path, test_plugins):
    config = TournamentConfig(defenders=("test-crasher", "test-raiser", "greedy"),
                              attackers=("drone",), arenas=("small",), seeds=2, name="bad")
    with Store(tmp_path / "r.sqlite") as store:
        result = run_tournament(store, config, jobs=2)
        rows = {(m["defender"], m["seed_index"]): m for m in store.matches(result.run.id)}
    assert len(rows) == 6 and result.run.finished
    assert (result.faults, result.errors) == (4, 0)  # strategies' faults, none of the tool's
    for i in range(2):
        # A plugin plays in a process of its own (isolation auto): its death is its fault.
        assert rows["test-crasher", i]["status"] == "crash"
        assert rows["test-crasher", i]["at_fault"] == "defender"
        assert "process died" in rows["test-crasher", i]["message"]
        assert rows["test-raiser", i]["status"] == "strategy_error"
        assert rows["test-raiser", i]["at_fault"] == "defender"
        assert rows["greedy", i]["status"] == "normal"


def test_resume_plays_only_what_is_missing(tmp_path):
    played = []

    def stop_after_five(task, row):
        played.append(task_key(task))
        if len(played) == 5:
            raise KeyboardInterrupt

    with Store(tmp_path / "r.sqlite") as store:
        with pytest.raises(KeyboardInterrupt):
            run_tournament(store, SMALL, executor="serial", on_match=stop_after_five)
        run = store.run("small-test")
        assert run.stored == 5 and run.finished is None
        again = []
        result = run_tournament(store, SMALL, executor="serial",
                                on_match=lambda t, r: again.append(task_key(t)))
        assert result.skipped == 5 and result.played == 7
        assert not set(again) & set(played)
        assert store.run("small-test").stored == 12 and store.run("small-test").finished
        assert run_tournament(store, SMALL, executor="serial").played == 0


def test_same_name_with_another_configuration_is_refused(tmp_path):
    with Store(tmp_path / "r.sqlite") as store:
        run_tournament(store, SMALL, executor="serial")
        other = TournamentConfig(defenders=("stay",), attackers=("drone",), arenas=("small",),
                                 seeds=1, name="small-test")
        with pytest.raises(TournamentError, match="exists with another configuration"):
            run_tournament(store, other, executor="serial")
        # --resume takes the stored configuration, whatever is given.
        assert run_tournament(store, other, executor="serial", resume="small-test").played == 0


def test_a_run_of_the_same_name_made_meanwhile_with_another_configuration_is_refused(
        tmp_path, monkeypatch):
    """Two processes start runs of one name but other configurations at once: the second
    looks, finds none, and the first makes it before the second's insert (which then finds
    the first's run). The second is refused, as if it had come later, and stores nothing."""
    path = tmp_path / "r.sqlite"
    other = TournamentConfig(defenders=("stay",), attackers=("drone",), arenas=("small",),
                             seeds=1, name="small-test")
    with Store(path) as first, Store(path) as second:
        first_create = Store.create_run

        def made_meanwhile(store, *args, **kwargs):
            if store is second:  # the first process's run is made between the two steps
                run_tournament(first, SMALL, executor="serial")
            return first_create(store, *args, **kwargs)

        monkeypatch.setattr(Store, "create_run", made_meanwhile)
        with pytest.raises(TournamentError, match="exists with another configuration"):
            run_tournament(second, other, executor="serial")
        run = second.run("small-test")
        assert run.stored == run.total == SMALL.total
        assert {m["defender"] for m in second.matches(run.id, details=False)} == {
            "greedy", "assign"}


def test_a_run_is_not_deleted_without_force_before_its_first_match_is_claimed(tmp_path):
    """A run holds no match's claim before its first (nor a league between its batches):
    ``delete`` without ``--force`` went through there, and the run then failed."""
    path = tmp_path / "r.sqlite"
    refusals = []

    def delete_meanwhile(total: int, stored: int) -> None:
        with Store(path) as other, pytest.raises(TournamentError) as refused:
            other.delete_run(other.run("small-test").id)
        refusals.append(str(refused.value))

    with Store(path) as store:
        result = run_tournament(store, SMALL, executor="serial", on_start=delete_meanwhile)
        assert result.played == SMALL.total and result.run.finished
        assert not list(store.db.execute("SELECT * FROM claims"))  # let go when done
    assert len(refusals) == 1 and "is being played" in refusals[0]


def test_bad_specs_fail_before_any_match(tmp_path):
    from tournament.errors import SpecError

    bad = TournamentConfig(defenders=("greedy", "nope"), attackers=("drone",),
                           arenas=("small",), seeds=1)
    with Store(tmp_path / "r.sqlite") as store, pytest.raises(SpecError, match="unknown "):
        run_tournament(store, bad, executor="serial")


@pytest.mark.parametrize("twice", [{"arenas": ("small", "small")},
                                   {"defenders": ("greedy", "greedy")},
                                   {"attackers": ("drone", "drone")}])
def test_an_entry_listed_twice_is_refused_before_a_run_is_made(tmp_path, twice):
    from tournament.errors import EntryError

    config = dataclasses.replace(SMALL, name="twice", **twice)
    key = next(iter(twice))
    with Store(tmp_path / "r.sqlite") as store:
        with pytest.raises(EntryError, match=f"{key}: '.*' is listed twice"):
            run_tournament(store, config, executor="serial")
        assert store.find_run("twice") is None


def count(db: Path) -> int:
    try:
        with sqlite3.connect(db, timeout=5) as con:
            return con.execute("SELECT COUNT(*) FROM matches").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def test_sigkill_loses_at_most_the_matches_in_flight(tmp_path, test_plugins):
    db = tmp_path / "kill.sqlite"
    args = [sys.executable, "-m", "tournament.cli", "run", "--db", str(db), "--name", "kill",
            "--defenders", "test-dawdler:seconds=0.01", "greedy", "--attackers", "drone",
            "random-walk", "--arenas", "small", "thesis-300", "--seeds", "8", "--jobs", "2"]
    env = dict(os.environ)
    process = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 120
    while count(db) < 6 and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    stored = count(db)
    assert 6 <= stored < 64, process.stderr.read().decode()[-2000:]
    with Store(db) as store:
        assert store.integrity() == "ok"
        run = store.run("kill")
        assert run.finished is None and run.stored == stored
    finish = subprocess.run(args, env=env, capture_output=True, text=True, check=False)
    assert finish.returncode == 0, finish.stderr[-2000:]
    with Store(db) as store:
        run = store.run("kill")
        assert run.stored == run.total == 64 and run.finished
        keys = [task_key(m) for m in store.matches(run.id)]
        assert len(keys) == len(set(keys)) == 64


def test_every_pairing_plays_a_seed_index_from_the_same_starts_and_old_runs_keep_theirs(
        tmp_path):
    from tournament.runs.runner import match_task

    config = TournamentConfig(defenders=("stay", "greedy"), attackers=("scripted", "drone"),
                              arenas=("thesis-300",), seeds=3, name="paired")
    with Store(tmp_path / "p.sqlite") as store:
        run = run_tournament(store, config, executor="serial").run
        matches = list(store.matches(run.id, records=True))
    starts: dict[int, set] = {}
    for m in matches:
        record = m["record"]
        starts.setdefault(m["seed_index"], set()).add(
            (tuple(record["attacker_positions"][0]), record["seed"]))
    assert all(len(s) == 1 for s in starts.values()) and len(starts) == 3
    assert run.config["pairing"] == "seed"
    stored_before = {k: v for k, v in config.to_dict().items() if k != "pairing"}
    old = TournamentConfig.from_dict(stored_before, name="paired")
    assert old.pairing == "match"  # resumed as it was played
    key = ("thesis-300", "greedy", "drone", 1)
    assert match_task(old, key)["seed"] == derive_seed(0, *key, pairing="match")
    assert match_task(config, key)["seed"] == match_task(config, ("thesis-300", "stay",
                                                                   "scripted", 1))["seed"]


def test_a_runs_pool_workers_are_forked_with_the_engines_loaded():
    # ``tournament play`` leaves them to its worker; a run's forked workers inherit them
    probe = ("import sys\nimport tournament.runs.runner\n"
             "print('tournament.play.engines' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout.split()
    assert out == ["True"]


def test_a_run_played_again_names_the_pairings_stored_from_other_code(tmp_path, monkeypatch):
    from tournament.runs import identity

    config = TournamentConfig(defenders=("stay", "greedy"), attackers=("drone", "scripted"),
                              arenas=("small",), seeds=2, name="r")
    with Store(tmp_path / "c.sqlite") as store:
        assert run_tournament(store, config, executor="serial").changed == []
        assert run_tournament(store, config, executor="serial").changed == []  # as stored
        real = identity.code_version
        monkeypatch.setattr(identity, "code_version", lambda cls, plugin=None: (
            "greedy, edited" if getattr(cls, "name", "") == "greedy" else real(cls, plugin)))
        again = run_tournament(store, config, executor="serial")
        assert again.changed == [("greedy", "drone"), ("greedy", "scripted")]
        assert again.played == 0 and again.run.stored == 8  # kept as they were stored
        fresh = run_tournament(store, dataclasses.replace(config, name="new"),
                               executor="serial")
        assert (fresh.played, fresh.reused, fresh.changed) == (4, 4, [])


def test_a_run_played_again_names_the_pairings_of_an_arena_that_changed(tmp_path, monkeypatch):
    # the arena played second changed: every pairing's matches on it were stored from it as
    # it was, though each pairing's first stored match (on the other arena) is unchanged
    from tournament.runs import identity

    config = TournamentConfig(defenders=("stay", "greedy"), attackers=("drone",),
                              arenas=("small", "dlp-9v4"), seeds=1, name="r")
    with Store(tmp_path / "a.sqlite") as store:
        assert run_tournament(store, config, executor="serial").changed == []
        real = identity.arena_part
        monkeypatch.setattr(identity, "arena_part", lambda arena, engine: (
            "edited" if arena.name == "dlp-9v4" else real(arena, engine)))
        again = run_tournament(store, config, executor="serial")
        assert again.changed == [("greedy", "drone"), ("stay", "drone")]
        assert again.played == 0


def test_a_run_another_process_writes_into_meanwhile_loses_its_stamp(tmp_path):
    """Two processes playing one run, perhaps of other code: the stamp (which lets ``show``
    skip its check) is kept only where every match stored since it was kept is this
    process's own."""
    from tournament import digests

    path = tmp_path / "race.sqlite"
    with Store(path) as store:
        alone = run_tournament(store, dataclasses.replace(SMALL, name="alone"),
                               executor="serial").run
        assert store.stamp(alone.id) == digests.code_stamp()
    other = Store(path)  # another process's view of the database
    written: list[int] = []

    def meanwhile(task, row) -> None:
        if not written:  # one match of another's stored while this run plays
            columns = [c[1] for c in other.db.execute("PRAGMA table_info(matches)")
                       if c[1] not in ("id", "run_id", "seed_index")]
            run_id = other.find_run("raced").id
            other.db.execute(f"INSERT INTO matches (run_id, seed_index, {', '.join(columns)}) "
                             f"SELECT ?, 99, {', '.join(columns)} FROM matches LIMIT 1",
                             (run_id,))
            written.append(run_id)

    with Store(path) as store:
        raced = run_tournament(store, dataclasses.replace(SMALL, name="raced", seed=5),
                               executor="serial", on_match=meanwhile).run
        assert written and store.stamp(raced.id) is None
    other.close()
