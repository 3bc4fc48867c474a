"""The results database: SQLite in WAL mode, one row per run and one per match.

Each match is committed in its own transaction as it finishes, under a unique key (run,
arena, defender, attacker, seed index), so a run killed at any moment keeps every match it
finished, never stores one twice, and a later run with the same name plays only the rest.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tournament.errors import TournamentError

SCHEMA_VERSION = 1

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL UNIQUE,
    config TEXT NOT NULL,
    versions TEXT NOT NULL,
    total INTEGER NOT NULL,
    started TEXT NOT NULL,
    finished TEXT
);
CREATE TABLE IF NOT EXISTS matches (
    id INTEGER PRIMARY KEY,
    run_id INTEGER NOT NULL REFERENCES runs(id),
    arena TEXT NOT NULL,
    defender TEXT NOT NULL,
    attacker TEXT NOT NULL,
    seed_index INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    status TEXT NOT NULL,
    end_reason TEXT NOT NULL,
    at_fault TEXT,
    message TEXT,
    steps INTEGER NOT NULL,
    infiltrations INTEGER NOT NULL,
    interceptions INTEGER NOT NULL,
    active INTEGER NOT NULL,
    wall_s REAL NOT NULL,
    outcome TEXT NOT NULL,
    planning TEXT NOT NULL,
    record TEXT,
    finished TEXT NOT NULL,
    UNIQUE (run_id, arena, defender, attacker, seed_index)
);
"""

MATCH_COLUMNS = ("arena", "defender", "attacker", "seed_index", "seed", "status", "end_reason",
                 "at_fault", "message", "steps", "infiltrations", "interceptions", "active",
                 "wall_s")


def now() -> str:
    """The current time, ISO 8601 in UTC."""
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


@dataclass(frozen=True)
class Run:
    """A stored run."""

    id: int
    name: str
    config: dict[str, Any]
    versions: dict[str, str]
    total: int
    started: str
    finished: str | None
    stored: int

    def to_dict(self) -> dict[str, Any]:
        """The run as a JSON-ready dict."""
        return {"id": self.id, "name": self.name, "config": self.config,
                "versions": self.versions, "total": self.total, "stored": self.stored,
                "started": self.started, "finished": self.finished}


class Store:
    """A tournament results database."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise TournamentError(f"{self.path}: is a directory, not a database file")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise TournamentError(f"{self.path}: cannot create its folder: {exc.strerror}"
                                  ) from None
        try:
            self.db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=NORMAL")
            self.db.execute("PRAGMA foreign_keys=ON")
            self.db.executescript(SCHEMA)
            row = self.db.execute("SELECT value FROM meta WHERE key='schema'").fetchone()
            if row is None:
                self.db.execute("INSERT INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
            elif int(row[0]) != SCHEMA_VERSION:
                raise TournamentError(f"{self.path}: schema version {row[0]}, this tool "
                                      f"reads {SCHEMA_VERSION}")
        except sqlite3.DatabaseError as exc:
            raise TournamentError(f"{self.path}: not a results database ({exc})") from None
        except sqlite3.Error as exc:
            raise TournamentError(f"{self.path}: cannot be opened: {exc}") from None

    def close(self) -> None:
        """Close the connection."""
        self.db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- runs -----------------------------------------------------------------------------

    def create_run(self, name: str, config: dict[str, Any], versions: dict[str, str],
                   total: int) -> Run:
        """A new run row."""
        self.db.execute(
            "INSERT INTO runs (name, config, versions, total, started) VALUES (?, ?, ?, ?, ?)",
            (name, json.dumps(config, sort_keys=True), json.dumps(versions), total, now()),
        )
        return self.run(name)

    def finish_run(self, run_id: int) -> None:
        """Mark a run finished (all its matches stored)."""
        self.db.execute("UPDATE runs SET finished = ? WHERE id = ?", (now(), run_id))

    def _run_from_row(self, row: tuple) -> Run:
        stored = self.db.execute("SELECT COUNT(*) FROM matches WHERE run_id = ?",
                                 (row[0],)).fetchone()[0]
        return Run(row[0], row[1], json.loads(row[2]), json.loads(row[3]), row[4], row[5],
                   row[6], stored)

    def run(self, name_or_id: str | int | None = None) -> Run:
        """A run by name or id (the latest when None)."""
        columns = "id, name, config, versions, total, started, finished"
        if name_or_id is None:
            row = self.db.execute(f"SELECT {columns} FROM runs ORDER BY id DESC LIMIT 1"
                                  ).fetchone()
            if row is None:
                raise TournamentError(f"{self.path}: holds no run yet")
            return self._run_from_row(row)
        row = self.db.execute(f"SELECT {columns} FROM runs WHERE name = ?",
                              (str(name_or_id),)).fetchone()
        if row is None and str(name_or_id).isdigit():
            row = self.db.execute(f"SELECT {columns} FROM runs WHERE id = ?",
                                  (int(name_or_id),)).fetchone()
        if row is None:
            names = [r[0] for r in self.db.execute("SELECT name FROM runs ORDER BY id")]
            raise TournamentError(f"{self.path}: no run {name_or_id!r} (runs: "
                                  f"{', '.join(names) or 'none'})")
        return self._run_from_row(row)

    def find_run(self, name: str) -> Run | None:
        """The run called ``name``, if any."""
        try:
            return self.run(name)
        except TournamentError:
            return None

    def runs(self) -> list[Run]:
        """Every run, oldest first."""
        rows = self.db.execute(
            "SELECT id, name, config, versions, total, started, finished FROM runs ORDER BY id"
        ).fetchall()
        return [self._run_from_row(r) for r in rows]

    # -- matches --------------------------------------------------------------------------

    def done_keys(self, run_id: int) -> set[tuple[str, str, str, int]]:
        """(arena, defender, attacker, seed_index) of every stored match of a run."""
        rows = self.db.execute(
            "SELECT arena, defender, attacker, seed_index FROM matches WHERE run_id = ?",
            (run_id,))
        return {tuple(r) for r in rows}  # type: ignore[misc]

    def add_match(self, run_id: int, row: dict[str, Any], *, keep_record: bool = True) -> bool:
        """Store one finished match in its own transaction; False if it was already stored."""
        values = [row[c] for c in MATCH_COLUMNS]
        cursor = self.db.execute(
            f"INSERT OR IGNORE INTO matches (run_id, {', '.join(MATCH_COLUMNS)}, outcome, "
            f"planning, record, finished) VALUES (?, {', '.join('?' * len(MATCH_COLUMNS))}, "
            f"?, ?, ?, ?)",
            [run_id, *values, json.dumps(row["outcome"]), json.dumps(row["planning"]),
             json.dumps(row["record"]) if keep_record and row.get("record") else None, now()],
        )
        return cursor.rowcount == 1

    def matches(self, run_id: int, *, records: bool = False) -> Iterator[dict[str, Any]]:
        """Every stored match of a run, as dicts (with the full record when asked)."""
        extra = ", record" if records else ""
        rows = self.db.execute(
            f"SELECT id, {', '.join(MATCH_COLUMNS)}, outcome, planning, finished{extra} "
            "FROM matches WHERE run_id = ? ORDER BY arena, defender, attacker, seed_index",
            (run_id,),
        )
        for r in rows:
            out = {"id": r[0], **dict(zip(MATCH_COLUMNS, r[1:15], strict=True))}
            out["outcome"] = json.loads(r[15])
            out["planning"] = json.loads(r[16])
            out["finished"] = r[17]
            if records:
                out["record"] = json.loads(r[18]) if r[18] else None
            yield out

    def match_record(self, match_id: int) -> dict[str, Any]:
        """The full match record of one stored match."""
        row = self.db.execute("SELECT record FROM matches WHERE id = ?", (match_id,)).fetchone()
        if row is None:
            raise TournamentError(f"{self.path}: no match {match_id}")
        if row[0] is None:
            raise TournamentError(f"{self.path}: match {match_id} has no record (it failed "
                                  "before one was made)")
        return json.loads(row[0])

    def integrity(self) -> str:
        """SQLite's own integrity check ("ok" when the file is sound)."""
        return self.db.execute("PRAGMA integrity_check").fetchone()[0]
