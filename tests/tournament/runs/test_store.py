"""The results database: the tool's own or refused, never written into; clear errors for
read-only, locked and damaged files; an older schema migrated; matches claimed, so processes
sharing a run play each match once."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import sqlite3
import subprocess
import sys
import threading
import time

import pytest

from tests.conftest import ROOT
from tournament.cli import main
from tournament.errors import TournamentError
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import run_tournament
from tournament.runs.store import APPLICATION_ID, SCHEMA_VERSION, Store, store_error


def digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_new_store_is_marked(tmp_path):
    Store(tmp_path / "r.sqlite").close()
    with sqlite3.connect(tmp_path / "r.sqlite") as con:
        assert con.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
        assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION


@pytest.mark.parametrize("tables", [
    "CREATE TABLE users (id INTEGER, name TEXT)",
    "CREATE TABLE runs (id INTEGER); CREATE TABLE matches (x TEXT)",  # same names, not ours
])
def test_another_programs_database_is_refused_and_left_untouched(tmp_path, capsys, tables):
    path = tmp_path / "app.sqlite"
    with sqlite3.connect(path) as con:
        con.executescript(tables)
    before = digest(path)
    for argv in (["run", "--arenas", "small", "--seeds", "1", "--defenders", "stay",
                  "--attackers", "drone"], ["runs"], ["show"]):
        assert main([*argv, "--db", str(path)]) == 2
        err = capsys.readouterr().err
        assert "not a results database of this tool" in err and "Traceback" not in err
    assert digest(path) == before
    with sqlite3.connect(path) as con:
        names = {r[0] for r in con.execute("SELECT name FROM sqlite_master")}
    assert "meta" not in names and "claims" not in names


def test_a_file_marked_by_another_program_is_refused(tmp_path):
    path = tmp_path / "other.sqlite"
    with sqlite3.connect(path) as con:
        con.execute("PRAGMA application_id = 1234")
    with pytest.raises(TournamentError, match="belongs to another program"):
        Store(path)


def test_a_newer_schema_is_refused_by_name(tmp_path):
    path = tmp_path / "new.sqlite"
    Store(path).close()
    with sqlite3.connect(path) as con:
        con.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    with pytest.raises(TournamentError, match=f"schema {SCHEMA_VERSION + 1}"):
        Store(path)


def test_a_schema_1_store_is_migrated_and_keeps_its_runs(tmp_path):
    path = tmp_path / "old.sqlite"
    config = TournamentConfig(defenders=("stay",), attackers=("drone",), arenas=("small",),
                              seeds=2, name="old")
    with Store(path) as store:
        run_tournament(store, config, executor="serial")
    with sqlite3.connect(path) as con:  # back to how schema 1 left files
        con.execute("DROP TABLE claims")
        con.execute("PRAGMA application_id = 0")
        con.execute("PRAGMA user_version = 0")
        con.execute("UPDATE meta SET value = '1' WHERE key = 'schema'")
    with Store(path, readonly=True) as store:  # read as it is
        assert store.run("old").stored == 2
    with Store(path) as store:  # migrated on first write access
        assert store.run("old").stored == 2
    with sqlite3.connect(path) as con:
        assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        assert con.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0


def test_a_schema_2_store_gains_the_score_columns_and_summarises_alike(tmp_path):
    from tournament.runs.summary import summary

    path = tmp_path / "v2.sqlite"
    config = TournamentConfig(defenders=("stay", "greedy"), attackers=("scripted", "drone"),
                              arenas=("small",), seeds=3, name="v2")
    with Store(path) as store:
        run = run_tournament(store, config, executor="serial").run
        scored = list(store.summary_rows(run.id))
        expected = summary(store.summary_table(run.id))
    assert expected == summary(scored)
    with sqlite3.connect(path) as con:  # back to how schema 2 left files
        con.execute("DROP INDEX matches_scores")
        for column in ("fingerprint", "plan_mean_d", "plan_mean_a", "plan_max_d",
                       "plan_max_a"):
            con.execute(f"ALTER TABLE matches DROP COLUMN {column}")
        con.execute("PRAGMA user_version = 2")
    with Store(path, readonly=True) as store:  # read as it is, from each match's JSON
        assert summary(store.summary_table(run.id)) == expected
    with Store(path) as store:  # migrated on first write access
        assert list(store.summary_rows(run.id)) == scored
        plan = store.db.execute("EXPLAIN QUERY PLAN SELECT fingerprint FROM matches "
                                "INDEXED BY matches_scores WHERE run_id = ?", (run.id,))
        assert "COVERING INDEX matches_scores" in str(plan.fetchall())
    with sqlite3.connect(path) as con:
        assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION


def test_the_summary_table_is_read_in_blocks_and_keeps_each_label_once(tmp_path, monkeypatch):
    import tournament.runs.store as store_module
    from tournament.runs.summary import summary

    config = TournamentConfig(defenders=("stay", "greedy"), attackers=("scripted",),
                              arenas=("small",), seeds=5, name="blocks")
    with Store(tmp_path / "b.sqlite") as store:
        run = run_tournament(store, config, executor="serial").run
        whole = store.summary_table(run.id)
        monkeypatch.setattr(store_module, "SCORE_BLOCK", 3)  # 10 rows: blocks of 3, 3, 3, 1
        blocks = store.summary_table(run.id)
        rows = list(store.summary_rows(run.id))
    assert blocks.size == whole.size == len(rows) == 10
    for key in rows[0]:
        assert list(blocks.column(key)) == list(whole.column(key)) == [r[key] for r in rows]
    defenders = blocks.column("defender")
    assert len({id(d) for d in defenders}) == 2  # one object per label, not one per match
    assert summary(blocks) == summary(rows)
    from tournament.runs.match_table import MatchTable

    for key in ("arena", "defender", "attacker", "status", "at_fault"):  # coded as read
        labels, codes = blocks.codes(key)
        expected_labels, expected = MatchTable.of(rows).codes(key)
        assert labels == expected_labels and codes.tolist() == expected.tolist()


def test_the_summary_table_reads_faults_failures_and_missing_fingerprints_as_the_rows(
        tmp_path):
    from tournament.runs.summary import summary

    config = TournamentConfig(defenders=("stay", "greedy"), attackers=("scripted", "drone"),
                              arenas=("small",), seeds=6, name="odd")
    with Store(tmp_path / "o.sqlite") as store:
        run = run_tournament(store, config, executor="serial").run
        ids = [r[0] for r in store.db.execute("SELECT id FROM matches ORDER BY id")]
        store.db.execute("UPDATE matches SET status = 'error', at_fault = NULL WHERE id = ?",
                         (ids[1],))  # the tool's failure: left out of the scores
        store.db.execute("UPDATE matches SET status = 'timeout', at_fault = 'defender', "
                         "active = 2 WHERE id = ?", (ids[4],))  # the defender's: forfeited
        store.db.execute("UPDATE matches SET fingerprint = NULL WHERE id = ?", (ids[7],))
        table = store.summary_table(run.id)
        rows = list(store.summary_rows(run.id))
    assert table.size == len(rows) == 24
    for key in rows[0]:
        assert list(table.column(key)) == [r[key] for r in rows]
    from tournament.runs.match_table import MatchTable

    labels, codes = table.codes("status")
    assert sorted(labels) == ["error", "normal", "timeout"]
    expected_labels, expected = MatchTable.of(rows).codes("status")
    assert labels == expected_labels and codes.tolist() == expected.tolist()
    assert summary(table) == summary(rows)


def test_the_planning_sample_is_every_kth_match_in_the_order_stored(tmp_path):
    config = TournamentConfig(defenders=("stay",), attackers=("scripted", "drone"),
                              arenas=("small",), seeds=4, name="a")
    with Store(tmp_path / "p.sqlite") as store:
        first = run_tournament(store, config, executor="serial").run
        run_tournament(store, dataclasses.replace(config, name="b"), executor="serial")
        samples = {"one range": [store.planning_sample(first.id, n) for n in (3, 8, 100)]}
        for row, seed_index in zip(list(store.matches(first.id, records=True))[:4],
                                   (10, 11, 12, 13), strict=True):
            store.add_match(first.id, {**row, "seed_index": seed_index})
        samples["interleaved"] = [store.planning_sample(first.id, n) for n in (3, 8, 100)]
        ids = [r[0] for r in store.db.execute("SELECT id FROM matches WHERE run_id = ? "
                                              "ORDER BY id", (first.id,))]
        planning = dict(store.db.execute("SELECT id, planning FROM matches"))
    assert len(ids) == 12 and ids[-1] - ids[0] + 1 > 12  # "b" played in between
    for name, stored in (("one range", ids[:8]), ("interleaved", ids)):
        for sample, every in zip(samples[name], (-(-len(stored) // 3), -(-len(stored) // 8),
                                                 1), strict=True):
            assert [json.dumps(m["planning"]) for m in sample] == [
                planning[i] for i in stored[::every]]


def test_reading_the_summary_table_leaves_the_cycle_collector_as_it_found_it(tmp_path):
    import gc

    config = TournamentConfig(defenders=("stay",), attackers=("scripted",), arenas=("small",),
                              seeds=2, name="gc")
    with Store(tmp_path / "g.sqlite") as store:
        run = run_tournament(store, config, executor="serial").run
        try:
            for running in (True, False):
                (gc.enable if running else gc.disable)()
                assert store.summary_table(run.id).size == 2
                assert gc.isenabled() is running
        finally:
            gc.enable()


def test_the_summary_tables_two_queries_see_the_same_matches(tmp_path):
    """The pairings and the matches' numbers are read apart: a match another process stores
    between the two is in neither."""
    config = TournamentConfig(defenders=("stay",), attackers=("scripted",), arenas=("small",),
                              seeds=3, name="live")

    class Meanwhile:
        """The reader's connection, with a match stored before its second query."""

        def __init__(self, db):
            self.db, self.queries = db, 0

        def execute(self, sql, *args):
            if sql.startswith("SELECT"):
                self.queries += 1
                if self.queries == 3:  # after the pairings, before the numbers
                    store.add_match(run.id, {**row, "seed_index": 7})
            return self.db.execute(sql, *args)

        def __getattr__(self, name):
            return getattr(self.db, name)

    with Store(tmp_path / "l.sqlite") as store:
        run = run_tournament(store, config, executor="serial").run
        row = next(store.matches(run.id, records=True))
        with Store(tmp_path / "l.sqlite", readonly=True) as reader:
            reader.db = Meanwhile(reader.db)  # type: ignore[assignment]
            during = reader.summary_table(run.id)
            assert reader.db.queries == 3  # the score index looked for, pairings, numbers
            after = reader.summary_table(run.id)
    assert during.size == len(during.column("defender")) == len(during.column("seed_index"))
    assert list(during.column("seed_index")) == [0, 1, 2]
    assert list(after.column("seed_index")) == [0, 1, 2, 7] and after.size == 4


def test_read_only_and_damaged_files_give_one_clear_line(tmp_path, capsys):
    path = tmp_path / "ro.sqlite"
    Store(path).close()
    path.chmod(0o444)
    try:
        assert main(["run", "--arenas", "small", "--seeds", "1", "--defenders", "stay",
                     "--attackers", "drone", "--db", str(path)]) == 2
        assert "is read-only" in capsys.readouterr().err
        assert main(["runs", "--db", str(path)]) == 0  # reading it is fine
    finally:
        path.chmod(0o644)
    damaged = tmp_path / "damaged.sqlite"
    damaged.write_bytes(b"SQLite format 3\x00" + os.urandom(4096))
    assert main(["runs", "--db", str(damaged)]) == 2
    err = capsys.readouterr().err
    assert "damaged.sqlite" in err and "Traceback" not in err


def test_a_locked_database_is_reported(tmp_path):
    path = tmp_path / "locked.sqlite"
    Store(path).close()
    holder = sqlite3.connect(path, isolation_level=None)
    holder.execute("BEGIN EXCLUSIVE")
    try:
        with Store(path, timeout=0.1) as store, pytest.raises(sqlite3.OperationalError) as err:
            store.create_run("r", {}, {}, 1)
        assert "is locked by another process" in str(store_error(path, err.value))
    finally:
        holder.execute("ROLLBACK")
        holder.close()


def test_claims_keep_a_match_to_one_process_and_lapse_with_it(tmp_path):
    path = tmp_path / "c.sqlite"
    key = ("small", "stay", "drone", 0)
    with Store(path) as first, Store(path) as second:
        run = first.create_run("c", {}, {}, 1)
        assert first.claim(run.id, key) and not second.claim(run.id, key)
        first.release_claims()
        assert second.claim(run.id, key)
    with sqlite3.connect(path) as con:  # a claim of a process that is gone
        con.execute("UPDATE claims SET owner = ?", (f"{os.uname().nodename}:999999999:x",))
    with Store(path) as third:
        assert third.claim(run.id, key)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_claim_lapses_when_its_pid_now_names_another_process(tmp_path):
    """A run killed (SIGKILL) leaves its claims; a process started later under the same pid
    kept them "alive": the run could not be finished, nor deleted without --force."""
    path = tmp_path / "c.sqlite"
    key = ("small", "stay", "drone", 0)
    with Store(path) as first, Store(path) as second:
        run = first.create_run("c", {}, {}, 1)
        assert first.claim(run.id, key)
        host, pid, token = first.owner.split(":")[:3]
        with open("/proc/self/stat") as stat:  # when this process started
            start = stat.read().rpartition(")")[2].split()[19]
        assert not second.claim(run.id, key)  # its process lives: the claim holds
        with sqlite3.connect(path) as con:  # the same pid, a process started at another time
            con.execute("UPDATE claims SET owner = ?",
                        (f"{host}:{pid}:{token}:{int(start) + 1}",))
        con.close()
        assert second.claim(run.id, key)
        second.hold_run(run.id)
        with sqlite3.connect(path) as con:
            con.execute("UPDATE claims SET owner = ?", (f"{host}:{pid}:{token}:1",))
        con.close()
        assert first.delete_run(run.id) == 0


def test_a_run_another_process_plays_is_deleted_only_by_force(tmp_path, capsys):
    path = tmp_path / "d.sqlite"
    key = ("small", "stay", "drone", 0)
    with Store(path) as player, Store(path) as other:
        run = player.create_run("d", {}, {}, 2)
        assert player.claim(run.id, key)
        with pytest.raises(TournamentError, match=r"run 'd' is being played \(by .*\); stop "
                                                  r"that first, or delete with --force"):
            other.delete_run(run.id)
        assert main(["delete", "d", "--yes", "--db", str(path)]) == 2
        assert "is being played" in capsys.readouterr().err
        assert other.run("d").id == run.id  # nothing deleted
        assert other.delete_run(run.id, force=True) == 0
        with pytest.raises(TournamentError, match="was deleted while it was played"):
            player.claim(run.id, ("small", "stay", "drone", 1))


def test_a_run_held_by_its_players_is_deleted_only_by_force_until_each_lets_go(tmp_path):
    path = tmp_path / "h.sqlite"
    with Store(path) as first, Store(path) as second, Store(path) as other:
        run = first.create_run("h", {}, {}, 2)
        first.hold_run(run.id)
        second.hold_run(run.id)  # each player holds its own claim of the run
        first.release_claims()
        with pytest.raises(TournamentError, match="is being played"):
            other.delete_run(run.id)
        assert first.claim(run.id, ("small", "stay", "drone", 0))  # no match's key taken
        second.release_claims()
        first.release_claims()
        assert other.delete_run(run.id) == 0
        with pytest.raises(TournamentError, match="was deleted while it was played"):
            first.hold_run(run.id)


def test_a_run_deleted_while_played_stays_deleted_for_its_player_after_a_new_run(tmp_path):
    """``delete --force`` of the latest run, then a new run: the new run takes another id, so
    the deleted run's player, still playing, stores nothing in it (SQLite gives the largest
    id again: the player's matches went into the new run, which said nothing)."""
    path = tmp_path / "d.sqlite"
    row = {"arena": "small", "defender": "greedy", "attacker": "drone", "seed_index": 0,
           "seed": 1, "status": "normal", "end_reason": "steps", "at_fault": None,
           "message": None, "steps": 1, "infiltrations": 0, "interceptions": 0, "active": 1,
           "wall_s": 0.0, "outcome": {}, "planning": {}, "record": None}
    with Store(path) as player, Store(path) as other:
        kept = other.create_run("kept", {}, {}, 1)
        played = player.create_run("played", {}, {}, 2)
        assert player.claim(played.id, ("small", "greedy", "drone", 0))
        assert other.delete_run(played.id, force=True) == 0
        new = other.create_run("new", {}, {}, 1)
        assert new.id > played.id > kept.id
        with pytest.raises(TournamentError, match="was deleted while it was played"):
            player.add_match(played.id, row)
        with pytest.raises(TournamentError, match="was deleted while it was played"):
            player.claim(played.id, ("small", "greedy", "drone", 1))
        assert other.run("new").stored == 0
        assert other.delete_run(kept.id) == 0  # an older one deleted: the mark stays
        assert other.create_run("newer", {}, {}, 1).id == new.id + 1
    with Store(path) as reopened:  # kept in the file
        assert reopened.delete_run(reopened.run("newer").id) == 0
        assert reopened.create_run("newest", {}, {}, 1).id == new.id + 2


def test_two_runs_on_one_database_share_the_work(tmp_path, test_plugins):
    db = tmp_path / "shared.sqlite"
    args = [sys.executable, "-m", "tournament.cli", "run", "--db", str(db), "--name", "both",
            "--defenders", "test-dawdler:seconds=0.005", "greedy", "--attackers", "drone",
            "--arenas", "small", "--seeds", "15", "--jobs", "1", "--json"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    outputs: list[subprocess.CompletedProcess] = []

    def run() -> None:
        outputs.append(subprocess.run(args, env=env, capture_output=True, text=True,
                                      check=False))

    threads = [threading.Thread(target=run) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    import json

    assert [o.returncode for o in outputs] == [0, 0], [o.stderr[-2000:] for o in outputs]
    played = [json.loads(o.stdout)["played"] for o in outputs]
    with Store(db, readonly=True) as store:
        run_ = store.run("both")
        assert run_.stored == run_.total == 30 and run_.finished
    assert sum(played) == 30 and min(played) > 0, played


def test_processes_opening_one_new_database_at_once_all_open_it(tmp_path):
    # each reads the file's marks in one transaction and waits for the switch to WAL: one
    # of them making the schema is neither "not a results database" nor "locked" to another
    code = ("import sys, time\nfrom tournament.runs.store import Store\n"
            "time.sleep(max(0.0, float(sys.argv[2]) - time.time()))\n"
            "with Store(sys.argv[1]) as store:\n    print(store.runs())")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for trial in range(6):
        at = time.time() + 0.8
        opening = [subprocess.Popen([sys.executable, "-c", code, str(tmp_path / f"{trial}.db"),
                                     repr(at + k * 1e-4 * trial)], env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                   for k in range(3)]
        results = [(p.wait(), p.communicate()) for p in opening]
        assert [code for code, _ in results] == [0, 0, 0], [err for _, (_, err) in results]


def test_a_new_database_appears_only_with_its_schema(tmp_path, monkeypatch):
    """A reader opening the file while another process makes its schema found it "empty, not
    a results database": the file is made whole beside its path and linked there."""
    path = tmp_path / "new.sqlite"
    seen: list[str] = []
    make = Store._add_identity

    def meanwhile(store):  # in the maker's schema transaction
        make(store)
        if not seen:
            with pytest.raises(TournamentError) as refused:
                Store(path, readonly=True)
            seen.append(str(refused.value))
            assert "no such results database" in seen[0]  # as before the maker came
            with Store(path, timeout=1.0) as other:  # another making it at once links first
                other.create_run("other's", {}, {}, 1)

    monkeypatch.setattr(Store, "_add_identity", meanwhile)
    with Store(path) as store:
        assert [r.name for r in store.runs()] == ["other's"]  # the other's file is used
    assert len(seen) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new.sqlite"]


def test_a_new_database_is_made_in_place_where_files_have_no_hard_links(tmp_path,
                                                                        monkeypatch):
    def refused(*args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "link", refused)
    with Store(tmp_path / "r.sqlite") as store:
        store.create_run("r", {}, {}, 1)
    con = sqlite3.connect(tmp_path / "r.sqlite")
    try:
        assert con.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
        assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    finally:
        con.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.sqlite"]


def test_a_run_that_cannot_start_is_not_registered(tmp_path, capsys):
    db = str(tmp_path / "r.sqlite")
    cup = tmp_path / "cup.toml"
    cup.write_text('name = "cup"\narenas = ["my-arena.toml"]\nseeds = 1\n'
                   'defenders = ["stay"]\nattackers = ["drone"]\n')
    assert main(["run", str(cup), "--db", db]) == 2
    assert "my-arena.toml" in capsys.readouterr().err
    (tmp_path / "my-arena.toml").write_text(
        (ROOT / "arenas" / "small.toml").read_text())
    assert main(["run", str(cup), "--db", db, "--jobs", "1"]) == 0


def test_validation_comes_before_the_run_name(tmp_path, capsys):
    db = str(tmp_path / "r.sqlite")
    assert main(["run", "--name", "c", "--arenas", "small", "--seeds", "1", "--defenders",
                 "stay", "--attackers", "drone", "--db", db, "--jobs", "1"]) == 0
    capsys.readouterr()
    for argv, fault in ((["--arenas", "nowhere"], "unknown arena 'nowhere'"),
                        (["--defenders", "nope"], "unknown strategy 'nope'"),
                        (["--defenders", "greedy:speed=2"], "has no parameter 'speed'")):
        assert main(["run", "--name", "c", "--seeds", "1", "--db", db, *argv]) == 2
        assert fault in capsys.readouterr().err


def test_a_schema_3_store_gains_match_identities_and_plays_its_old_matches_again(tmp_path):
    path = tmp_path / "v3.sqlite"
    config = TournamentConfig(defenders=("greedy",), attackers=("drone",), arenas=("small",),
                              seeds=2, name="v3")
    with Store(path) as store:
        run_tournament(store, config, executor="serial")
    with sqlite3.connect(path) as con:  # back to how schema 3 left files
        con.execute("DROP INDEX matches_identity")
        for column in ("identity", "reused"):
            con.execute(f"ALTER TABLE matches DROP COLUMN {column}")
        con.execute("PRAGMA user_version = 3")
    with Store(path) as store:  # old matches have no identity: never reused
        again = run_tournament(store, dataclasses.replace(config, name="again"),
                               executor="serial")
        assert (again.played, again.reused) == (2, 0)
        plan = store.db.execute("EXPLAIN QUERY PLAN SELECT id FROM matches WHERE identity = ?",
                                ("x",)).fetchall()
        assert "matches_identity" in str(plan)
    with sqlite3.connect(path) as con:
        assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION


def test_matches_say_which_each_was_copied_from_also_in_a_store_without_the_column(tmp_path):
    path = tmp_path / "reuse.sqlite"
    config = TournamentConfig(defenders=("greedy",), attackers=("drone",), arenas=("small",),
                              seeds=2, name="first")
    with Store(path) as store:
        run_tournament(store, config, executor="serial")
        grown = run_tournament(store, dataclasses.replace(config, seeds=3, name="grown"),
                               executor="serial").run
        listed = list(store.matches(grown.id, details=False, reused=True))
        sources = store.reused_sources(grown.id)
        plain = list(store.matches(grown.id, details=False))
    assert len(sources) == 2 and len(listed) == 3
    assert {m["id"]: m["reused"] for m in listed if m["reused"] is not None} == sources
    assert [{k: v for k, v in m.items() if k != "reused"} for m in listed] == plain
    with sqlite3.connect(path) as con:  # as schema 3 left files
        con.execute("DROP INDEX matches_identity")
        con.execute("ALTER TABLE matches DROP COLUMN reused")
    with Store(path, readonly=True) as store:
        assert [m["reused"] for m in store.matches(grown.id, reused=True)] == [None] * 3


def test_a_row_in_stored_form_is_stored_as_the_row_itself(tmp_path):
    import pickle

    from tournament.runs.pool import error_row, play_task
    from tournament.runs.runner import match_tasks
    from tournament.runs.store import StoredJSON, stored_form

    config = TournamentConfig(defenders=("greedy",), attackers=("drone",), arenas=("small",),
                              seeds=1, name="form")
    task = match_tasks(config)[0]
    rows = [play_task(task), error_row(task | {"seed_index": 1}, "worker_crash", "gone")]
    stored = {}
    for form in ("dict", "stored"):
        with Store(tmp_path / f"{form}.sqlite") as store:
            run = store.create_run("form", config.to_dict(), {}, 2)
            for row in rows:
                if form == "stored":  # made by a worker and sent through its pipe
                    row = pickle.loads(pickle.dumps(stored_form(row)))
                    assert isinstance(row["outcome"], StoredJSON)
                store.add_match(run.id, row)
            stored[form] = store.db.execute(
                "SELECT arena, defender, attacker, seed_index, status, steps, outcome, "
                "planning, record, fingerprint, plan_mean_d, plan_max_a FROM matches "
                "ORDER BY seed_index").fetchall()
    assert stored["stored"] == stored["dict"] and stored["dict"][1][8] is None


def test_finishing_a_finished_run_keeps_its_time(tmp_path):
    with Store(tmp_path / "f.sqlite") as store:
        run_ = store.create_run("r", {"seeds": 1}, {}, 0)
        store.finish_run(run_.id)
        store.db.execute("UPDATE runs SET finished = '2026-01-01T00:00:00Z' WHERE id = ?",
                         (run_.id,))
        store.finish_run(run_.id)
        assert store.run("r").finished == "2026-01-01T00:00:00Z"


def test_a_database_in_a_folder_that_does_not_exist_is_refused_and_no_folder_made(tmp_path):
    path = tmp_path / "typo" / "deeper" / "r.sqlite"
    with pytest.raises(TournamentError, match=r"r\.sqlite: no folder '.*typo/deeper' to make "
                                              r"the database in \(make it first"):
        Store(path)
    assert not (tmp_path / "typo").exists()


def test_a_mistyped_run_name_gets_a_did_you_mean(tmp_path):
    with Store(tmp_path / "n.sqlite") as store:
        store.create_run("default", {}, {}, 1)
        store.create_run("quick-look", {}, {}, 1)
        with pytest.raises(TournamentError, match=r"no run 'defualt' \(did you mean default\?; "
                                                  r"runs: default, quick-look\)$"):
            store.run("defualt")
        with pytest.raises(TournamentError, match=r"no run 'zzz' \(runs: default, quick-look\)$"):
            store.run("zzz")


def test_a_reader_leaves_no_files_beside_the_database(tmp_path):
    """Reading commands (``runs``, ``show``, ``report``) leave only the database: SQLite's
    ``-wal`` and ``-shm`` files, made for a reader too, go when it closes; and a reader
    cannot write."""
    path = tmp_path / "r.sqlite"
    with Store(path) as store:
        run_tournament(store, TournamentConfig(arenas=("small",), defenders=("stay",),
                                               attackers=("drone",), seeds=1), executor="serial")
    before = sorted(p.name for p in tmp_path.iterdir())
    with Store(path, readonly=True) as store:
        assert len(store.runs()) == 1
        with pytest.raises(sqlite3.OperationalError, match="readonly"):
            store.db.execute("DELETE FROM runs")
    assert sorted(p.name for p in tmp_path.iterdir()) == before == ["r.sqlite"]
    assert main(["runs", "--db", str(path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.sqlite"]


def test_a_reader_leaves_a_database_marked_read_only_as_it_is(tmp_path):
    """A file whose owner took its write permission away (``chmod a-w``) is read through
    SQLite's read-only mode, also by root (whom the permission does not stop): the log a
    killed writer left beside it is not written into it."""
    path = tmp_path / "m.sqlite"
    with Store(path) as store:
        run_tournament(store, TournamentConfig(arenas=("small",), defenders=("stay",),
                                               attackers=("drone",), seeds=1), executor="serial")
    writer = ("import os, sqlite3, sys\n"
              "db = sqlite3.connect(sys.argv[1], isolation_level=None)\n"
              "db.execute('PRAGMA wal_autocheckpoint = 0')\n"
              "db.execute(\"INSERT INTO meta VALUES ('left', 'by a killed writer')\")\n"
              "db.execute(\"DELETE FROM meta WHERE key LIKE 'summary:%'\")\n"
              "os._exit(0)\n")
    subprocess.run([sys.executable, "-c", writer, str(path)], check=True)
    assert (tmp_path / "m.sqlite-wal").stat().st_size > 0
    path.chmod(0o444)
    before = hashlib.sha256(path.read_bytes()).hexdigest()
    with Store(path, readonly=True) as store:
        assert len(store.runs()) == 1
        assert store.db.execute("SELECT value FROM meta WHERE key = 'left'").fetchone()
    assert hashlib.sha256(path.read_bytes()).hexdigest() == before
    assert main(["show", "--db", str(path)]) == 0  # nor is the summary kept in it
    with Store(path, readonly=True) as store:
        assert not store.db.execute("SELECT 1 FROM meta WHERE key LIKE 'summary:%'").fetchone()
