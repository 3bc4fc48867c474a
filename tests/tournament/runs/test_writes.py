"""Matches claimed and stored a block at a time."""

from __future__ import annotations

import pytest

from tournament.errors import TournamentError
from tournament.runs import writes
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import run_tournament
from tournament.runs.store import Store
from tournament.runs.writes import BLOCK, MatchWriter, claimed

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
        assert next(taken) == keys[0] and blocks == [BLOCK]  # a block is claimed as it is taken
        assert list(taken) == keys[3:]
        assert blocks == [min(BLOCK, len(keys) - i) for i in range(0, len(keys), BLOCK)]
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
