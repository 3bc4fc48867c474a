"""Matches claimed and stored a block at a time."""

from __future__ import annotations

import contextlib
import sqlite3
import threading
import time

import pytest

from tournament.errors import TournamentError
from tournament.runs import writes
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import run_tournament
from tournament.runs.store import Store
from tournament.runs.writes import BLOCK, CLAIM_BLOCK, MatchWriter, claimed

SMALL = TournamentConfig(arenas=("small",), defenders=("stay", "greedy"), attackers=("drone",),
                         seeds=BLOCK + 3)


def _rows(tmp_path) -> tuple[list[dict], list[tuple[str, str, str, int]]]:
    """Stored rows of a small run (as ``Store.matches`` gives them), and their keys."""
    with Store(tmp_path / "source.sqlite") as store:
        run = run_tournament(store, SMALL, executor="serial").run
        rows = list(store.matches(run.id, records=True))
    for row in rows:
        del row["id"], row["finished"]
    return rows, [(r["arena"], r["defender"], r["attacker"], r["seed_index"]) for r in rows]


def test_matches_are_claimed_a_block_at_a_time_and_others_left_out(tmp_path, monkeypatch):
    """One transaction claims each block; a match stored already or claimed by another live
    process is not handed out."""
    rows, keys = _rows(tmp_path)
    path = tmp_path / "c.sqlite"
    with Store(path) as mine, Store(path) as other:
        run = mine.create_run("c", {}, {}, len(keys))
        assert other.claim(run.id, keys[1])
        mine.add_matches(run.id, [rows[2]])
        blocks = []
        many = Store.claim_many
        monkeypatch.setattr(Store, "claim_many",
                            lambda self, r, ks: blocks.append(len(ks)) or many(self, r, ks))
        taken = claimed(mine, run.id, keys, lambda key: key)
        assert next(taken) == keys[0] and blocks == [CLAIM_BLOCK]  # claimed as it is taken
        assert list(taken) == keys[3:]
        assert blocks == [min(CLAIM_BLOCK, len(keys) - i)
                          for i in range(0, len(keys), CLAIM_BLOCK)]
        # the claimed ones are this store's: the other can take only its own again
        assert other.claim_many(run.id, keys) == [keys[1]]


def test_finished_matches_are_stored_when_a_block_fills_when_due_and_at_the_end(tmp_path,
                                                                               monkeypatch):
    rows, _ = _rows(tmp_path)
    with Store(tmp_path / "w.sqlite") as store:
        run = store.create_run("w", {}, {}, len(rows))
        with MatchWriter(store, run.id) as writer:
            for row in rows[:BLOCK - 1]:
                writer.add(row)
            assert store.run("w").stored == 0  # held
            writer.add(rows[BLOCK - 1])
            assert store.run("w").stored == BLOCK  # a full block
            now = [100.0]
            monkeypatch.setattr(writes.time, "monotonic", lambda: now[0])
            writer.add(rows[BLOCK])  # the first of a block, at 100 s
            assert store.run("w").stored == BLOCK
            now[0] += writes.EVERY
            writer.add(rows[BLOCK + 1])  # due: EVERY seconds later
            assert store.run("w").stored == BLOCK + 2
            monkeypatch.undo()
            writer.add(rows[BLOCK + 2])
        assert store.run("w").stored == BLOCK + 3  # the rest, at the end
        assert store.add_matches(run.id, rows[:2]) == 0  # stored already: none again


def test_matches_finished_before_ctrl_c_or_a_fault_are_stored(tmp_path):
    """A run stopped by Ctrl-C keeps what it finished; a fault of the tool's keeps it too,
    and a store that refuses the rows does not hide the fault that stopped the run."""
    rows, _ = _rows(tmp_path)
    with Store(tmp_path / "i.sqlite") as store:
        run = store.create_run("i", {}, {}, len(rows))
        with pytest.raises(KeyboardInterrupt), MatchWriter(store, run.id) as writer:
            writer.add(rows[0])
            raise KeyboardInterrupt
        with pytest.raises(RuntimeError, match="tool"), MatchWriter(store, run.id) as writer:
            writer.add(rows[1])
            raise RuntimeError("a fault of the tool")
        assert store.run("i").stored == 2
        with pytest.raises(RuntimeError, match="tool"), MatchWriter(store, run.id) as writer:
            writer.add(rows[2])
            store.db.execute("PRAGMA query_only = ON")  # the store now refuses every write
            raise RuntimeError("a fault of the tool")
        store.db.execute("PRAGMA query_only = OFF")
        assert store.run("i").stored == 2


def test_a_run_deleted_while_it_is_played_stops_at_its_next_block(tmp_path):
    rows, _ = _rows(tmp_path)
    with Store(tmp_path / "d.sqlite") as store:
        run = store.create_run("d", {}, {}, len(rows))
        writer = MatchWriter(store, run.id)
        writer.add(rows[0])
        store.db.execute("DELETE FROM runs WHERE id = ?", (run.id,))
        with pytest.raises(TournamentError, match="was deleted while it was played"):
            writer.flush()


def test_rows_a_failed_store_did_not_take_are_stored_when_the_run_ends(tmp_path):
    """A block the database could not take (another writer held it past the timeout, or
    Ctrl-C reached the store while it waited) is kept: the end of the run stores it."""
    rows, _ = _rows(tmp_path)
    path = tmp_path / "l.sqlite"
    with Store(path, timeout=0.1) as store:
        run = store.create_run("l", {}, {}, len(rows))
        with MatchWriter(store, run.id) as writer:
            for row in rows[:BLOCK - 1]:
                writer.add(row)
            blocker = sqlite3.connect(path, isolation_level=None)
            blocker.execute("BEGIN IMMEDIATE")  # another process writing, for longer
            with pytest.raises(sqlite3.OperationalError, match="locked"):
                writer.add(rows[BLOCK - 1])
            blocker.execute("ROLLBACK")
            blocker.close()
        assert store.run("l").stored == BLOCK


@pytest.mark.parametrize("executor", ["pool", "dask"])
def test_a_finished_match_is_stored_while_a_long_one_plays_on(tmp_path, test_plugins,
                                                              executor):
    """With the pool or Dask, a finished match waits at most about ``EVERY`` seconds to be
    stored, not until another match finishes (``serve`` and a SIGKILL see it stored)."""
    if executor == "dask":
        pytest.importorskip("dask.distributed")
    path = tmp_path / "e.sqlite"
    config = TournamentConfig(arenas=("small",), attackers=("drone",), seeds=1,
                              defenders=("stay", "test-dawdler:seconds=0.8"), time_limit=None)
    seen: dict[str, float] = {}
    stop = threading.Event()

    def watch() -> None:
        while not stop.is_set() and "stored" not in seen:
            with contextlib.suppress(sqlite3.OperationalError), \
                    contextlib.closing(sqlite3.connect(path)) as db:
                if db.execute("SELECT COUNT(*) FROM matches").fetchone()[0]:
                    seen["stored"] = time.monotonic()
            time.sleep(0.05)

    def on_match(task: dict, row: dict) -> None:
        seen[task["defender"]] = time.monotonic()
        if task["defender"] == "stay":
            threading.Thread(target=watch, daemon=True).start()

    with Store(path) as store:
        run_tournament(store, config, jobs=2, on_match=on_match,
                       **({"dask": "local"} if executor == "dask" else {}))
    stop.set()
    dawdler = seen["test-dawdler:seconds=0.8"]
    assert seen["stay"] < dawdler - 2.0  # the long match went on for seconds
    assert seen["stored"] < dawdler - 0.5
    assert seen["stored"] - seen["stay"] < writes.EVERY + 1.0
