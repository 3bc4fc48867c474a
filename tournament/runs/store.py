"""The results database: SQLite in WAL mode, one row per run and one per match.

Each match is committed in its own transaction as it finishes, under a unique key (run,
arena, defender, attacker, seed index), so a run killed at any moment keeps every match it
finished, never stores one twice, and a later run with the same name plays only the rest.
Before a match is played it is claimed, so that several processes running the same run share
its matches; a claim held by a process that is gone is taken over.

The file is marked as the tool's own (``PRAGMA application_id``, schema version in
``user_version``): a file of another program is refused, never written to.
"""

from __future__ import annotations

import gc
import itertools
import json
import os
import socket
import sqlite3
import stat
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tournament.choices import DEFAULT_DB
from tournament.errors import TournamentError
from tournament.text import clean, did_you_mean

if TYPE_CHECKING:
    from tournament.runs.match_table import MatchTable

SCHEMA_VERSION = 4
"""1: runs and matches (a ``meta`` table held the version); 2: marked file, match claims;
3: each match's play fingerprint and planning-time scalars as columns, in an index that
covers what a run's summary reads (so ``show`` never reads the JSON of 100,000 matches);
4: each match's identity (``tournament.runs.identity``), indexed, and the match a reused one was
copied from."""

APPLICATION_ID = 0x52464C47
"""``PRAGMA application_id`` of a results database ("RFLG")."""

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
    fingerprint INTEGER,
    plan_mean_d REAL,
    plan_mean_a REAL,
    plan_max_d REAL,
    plan_max_a REAL,
    UNIQUE (run_id, arena, defender, attacker, seed_index)
);
CREATE TABLE IF NOT EXISTS claims (
    run_id INTEGER NOT NULL REFERENCES runs(id),
    arena TEXT NOT NULL,
    defender TEXT NOT NULL,
    attacker TEXT NOT NULL,
    seed_index INTEGER NOT NULL,
    owner TEXT NOT NULL,
    claimed TEXT NOT NULL,
    PRIMARY KEY (run_id, arena, defender, attacker, seed_index)
);
"""
SCORES_INDEX = """
CREATE INDEX IF NOT EXISTS matches_scores ON matches (run_id, arena, defender, attacker,
    seed_index, status, at_fault, steps, infiltrations, interceptions, active, fingerprint,
    plan_mean_d, plan_mean_a, plan_max_d, plan_max_a)
"""
_SCORE_COLUMNS = {"fingerprint": "INTEGER", "plan_mean_d": "REAL", "plan_mean_a": "REAL",
                  "plan_max_d": "REAL", "plan_max_a": "REAL"}
IDENTITY_INDEX = "CREATE INDEX IF NOT EXISTS matches_identity ON matches (identity)"
_IDENTITY_COLUMNS = {"identity": "TEXT", "reused": "INTEGER"}
"""``identity``: the match's identity; ``reused``: the id of the match it was copied from."""
NOT_REUSED = ("error", "worker_crash", "worker_timeout")
"""Statuses of matches that failed on the tool's side (no result of the strategies): a run
that meets their identity plays them again."""
LAST_DELETED = "last_deleted_run"
"""The ``meta`` key of the highest id of a deleted run: a new run's id is above it, so a
process still playing a run deleted under it (``delete --force``) never stores into a new
run that took its id."""
STOPPED = "stopped:"
"""The ``meta`` key prefix of a run a league stopped playing (``Store.note_stop``)."""

LEAGUE = "league:"
"""The ``meta`` key prefix of the answer a league last gave on its run (``Store.keep_league``)."""
STAMP = "stamp:"
"""The ``meta`` key prefix of the code stamp a run's matches were all stored by
(``Store.keep_stamp``)."""
LEAGUE_ORDER = "league_order:"
"""The ``meta`` key prefix of the secret a league orders its run's samples by
(``Store.league_secret``)."""

LEAGUE_SAMPLE = ("These tables are of the matches the league chose to play, not of a round "
                 "robin: it played more of the pairings it needed to settle its ranking, so "
                 "their means and orders are not its ranking; the league's answer is.")
"""What ``show`` and ``report`` say of a league's stored matches."""
_OUR_TABLES = {"meta", "runs", "matches", "claims"}
_V1_TABLES = {"meta", "runs", "matches"}

MATCH_COLUMNS = ("arena", "defender", "attacker", "seed_index", "seed", "status", "end_reason",
                 "at_fault", "message", "steps", "infiltrations", "interceptions", "active",
                 "wall_s")


_INSERT_MATCH = (
    f"INSERT OR IGNORE INTO matches (run_id, {', '.join(MATCH_COLUMNS)}, outcome, planning, "
    f"record, finished, {', '.join(_SCORE_COLUMNS)}, identity) VALUES (?, "
    f"{', '.join('?' * (len(MATCH_COLUMNS) + 5 + len(_SCORE_COLUMNS)))})")

_SUMMARY_KEYS = ("arena", "defender", "attacker", "seed_index", "status", "at_fault", "steps",
                 "infiltrations", "interceptions", "active", "planning_mean_s_defender",
                 "planning_mean_s_attacker", "planning_max_s_defender", "planning_max_s_attacker",
                 "fingerprint")
_LABELS = frozenset(("arena", "defender", "attacker", "status", "at_fault"))
_PAIRING = ("arena", "defender", "attacker")
SCORE_BLOCK = 10_000
"""Score rows ``Store.summary_table`` reads at a time."""
_FLOAT_COLUMNS = frozenset(k for k in _SUMMARY_KEYS if k.startswith("planning_"))
_SCORE_SELECT = {"status": "nullif(status, 'normal')", "planning_mean_s_defender": "plan_mean_d",
                 "planning_mean_s_attacker": "plan_mean_a", "planning_max_s_defender": "plan_max_d",
                 "planning_max_s_attacker": "plan_max_a"}
"""How ``summary_table`` reads each field from the score index (a normal status, as most
are, as NULL: no string made per match)."""


def _number_block(values: tuple, key: str) -> Any:
    """A block of one numeric column of score rows as an array: float64 (NaN for NULL) for
    the planning times, else int64, or object where an integer column holds a NULL."""
    import numpy as np  # here, not at the top: listing runs needs no numpy

    if key in _FLOAT_COLUMNS:
        return np.array(values, dtype=np.float64)
    if None in values:
        return np.array(values, dtype=object)
    return np.array(values, dtype=np.int64)


@contextmanager
def _collector_paused() -> Iterator[None]:
    """Python's cycle collector paused (if it ran): rows of numbers and strings make no
    cycles, and the tuples of 100,000 rows set it off some 250 times, two of them over every
    object (a tenth to a quarter of the time of reading them)."""
    running = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if running:
            gc.enable()


def _score_columns(rows: Iterator[tuple], keys: tuple[str, ...]
                   ) -> tuple[dict[str, tuple[list[Any], Any]], dict[str, Any]]:
    """Score rows (fields ``keys``) as columns, read ``SCORE_BLOCK`` rows at a time: each
    label coded as it is read (in order of first appearance, as ``MatchTable.codes`` codes
    them), each number in an array; so the rows are never all held beside the columns."""
    import numpy as np  # here, not at the top: listing runs needs no numpy

    blocks: list[list[Any]] = [[] for _ in keys]
    index: dict[int, dict[Any, int]] = {k: {} for k, key in enumerate(keys) if key in _LABELS}
    with _collector_paused():
        while block := list(itertools.islice(rows, SCORE_BLOCK)):
            for k, values in enumerate(zip(*block, strict=True)):
                if k in index:
                    seen = index[k]
                    for label in dict.fromkeys(values):
                        seen.setdefault(label, len(seen))
                    blocks[k].append(np.fromiter(map(seen.__getitem__, values),
                                                 dtype=np.int64, count=len(values)))
                else:
                    blocks[k].append(_number_block(values, keys[k]))
    whole = [np.concatenate(b) if b else np.zeros(0, dtype=np.int64) for b in blocks]
    codes = {keys[k]: (list(seen), whole[k]) for k, seen in index.items()}
    return codes, {key: whole[k] for k, key in enumerate(keys) if k not in index}


def _planning_scalars(outcome: dict[str, Any]) -> list[float | None]:
    mean, top = outcome.get("planning_mean_s") or {}, outcome.get("planning_max_s") or {}
    return [mean.get("defender"), mean.get("attacker"), top.get("defender"),
            top.get("attacker")]


class StoredJSON(str):
    """JSON text of a match's outcome, planning times or record, made where the match was
    played (``stored_form``) and stored as it is."""


def stored_form(row: dict[str, Any]) -> dict[str, Any]:
    """A match's row as ``Store.add_match`` writes it: outcome, planning and record as JSON
    text, with the play fingerprint and the planning scalars. A worker makes it, so that the
    process holding the store only inserts it, and the pipe or network carries a few strings
    rather than nested lists."""
    # numpy: not at start-up
    from tournament.game.record import record_json
    from tournament.runs.match_table import play_fingerprint

    return row | {"fingerprint": play_fingerprint(row),
                  "planning_scalars": _planning_scalars(row["outcome"]),
                  "outcome": StoredJSON(json.dumps(row["outcome"])),
                  "planning": StoredJSON(json.dumps(row["planning"])),
                  "record": StoredJSON(record_json(row["record"])) if row.get("record") else None}


def _as_json(value: Any) -> str:
    return value if isinstance(value, StoredJSON) else json.dumps(value)


def _fingerprint_of_json(status: str, steps: int, infiltrations: int, interceptions: int,
                         outcome: str) -> int:
    from tournament.runs.match_table import play_fingerprint  # numpy: not at start-up

    return play_fingerprint({"status": status, "steps": steps, "infiltrations": infiltrations,
                             "interceptions": interceptions, "outcome": json.loads(outcome)})


def db_option(path: str | Path) -> str:
    """`` --db PATH`` for a command printed for the user to run on database ``path``, or ""
    for the default database (``$TOURNAMENT_DB``, else ``DEFAULT_DB`` here)."""
    import shlex

    default = os.environ.get("TOURNAMENT_DB") or DEFAULT_DB
    return "" if str(path) == default else f" --db {shlex.quote(str(path))}"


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
    stopped: str | None = None
    """Why a league playing the run stopped before every match was stored (``settled``,
    ``budget``), else None."""
    league: bool = False
    """Whether a league played the run (and kept its answer: ``Store.keep_league``)."""

    def to_dict(self) -> dict[str, Any]:
        """The run as a JSON-ready dict."""
        return {"id": self.id, "name": self.name, "config": self.config,
                "versions": self.versions, "total": self.total, "stored": self.stored,
                "started": self.started, "finished": self.finished, "stopped": self.stopped,
                "league": self.league}

    @property
    def state(self) -> str:
        """"finished TIME", "a league that stopped, REASON", or "unfinished"."""
        if self.finished:
            return f"finished {self.finished}"
        return f"a league that stopped, {self.stopped}" if self.stopped else "unfinished"


def _started(pid: int) -> str:
    """When process ``pid`` started (clock ticks since boot, from ``/proc``), or "" where
    that cannot be read."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rpartition(")")[2].split()[19]
    except (OSError, IndexError):
        return ""


def _owner() -> str:
    """This process, as a claim's owner: host, pid, a token and, where it can be read, when
    the process started (pids are reused)."""
    start = _started(os.getpid())
    return (f"{socket.gethostname()}:{os.getpid()}:{os.urandom(4).hex()}"
            + (f":{start}" if start else ""))


def _alive(owner: str) -> bool:
    """Whether the process that made a claim may still be playing it (on another host it
    cannot be checked: assumed alive). A process of its pid that started at another time
    took the pid of one that is gone."""
    host, _, rest = owner.partition(":")
    pid_text, _, rest = rest.partition(":")
    start = rest.partition(":")[2]
    if host != socket.gethostname() or not pid_text.isdigit():
        return True
    try:
        os.kill(int(pid_text), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    return not start or _started(int(pid_text)) in ("", start)


class Store:
    """A tournament results database (``readonly``: for commands that only read it)."""

    def __init__(self, path: str | Path, *, readonly: bool = False, timeout: float = 30.0
                 ) -> None:
        self.path = Path(path)
        self.readonly = readonly
        self.timeout = timeout
        self.owner = _owner()
        self.inserted: dict[int, int] = {}
        """Per run, the matches this store has inserted (``restamp`` tells its own writes
        from another process's by it)."""
        exists = self.path.exists()
        if exists:
            mode = os.stat(self.path).st_mode
            if stat.S_ISDIR(mode):
                raise TournamentError(f"{self.path}: is a directory, not a database file")
            if not stat.S_ISREG(mode):
                raise TournamentError(f"{self.path}: is not a regular file")
        elif readonly:
            raise TournamentError(f"{self.path}: no such results database (tournament run "
                                  "makes one; --db names another)")
        elif not self.path.parent.is_dir():  # a mistyped path makes no folders
            raise TournamentError(f"{self.path}: no folder {str(self.path.parent)!r} to make "
                                  "the database in (make it first, or give another path)")
        try:
            if not exists and not readonly:
                self._create()
            if readonly:
                self.db = self._reader()
            else:
                self.db = sqlite3.connect(self.path, timeout=timeout, isolation_level=None)
            self._open()
        except TournamentError:
            self._close_quietly()
            raise
        except sqlite3.Error as exc:
            self._close_quietly()
            raise store_error(self.path, exc) from None

    def _reader(self) -> sqlite3.Connection:
        """A connection that only reads. Where this process may write the file and its
        folder, it is a read-write one kept from writing (``query_only``), so that closing it
        removes the ``-wal`` and ``-shm`` files SQLite makes for readers too, as the last
        connection to a database does; elsewhere SQLite's read-only mode (also for a file its
        owner marked read-only, which root may write: closing would write a log into it)."""
        if self._may_write() and os.access(self.path.resolve().parent, os.W_OK):
            db = sqlite3.connect(self.path, timeout=self.timeout, isolation_level=None)
            db.execute("PRAGMA query_only = ON")
            return db
        return sqlite3.connect(f"{self.path.resolve().as_uri()}?mode=ro", uri=True,
                               timeout=self.timeout, isolation_level=None)

    def _may_write(self) -> bool:
        """Whether this process may write the file, and its owner has not marked it
        read-only (root may write such a file: a reading command does not)."""
        try:
            return bool(self.path.stat().st_mode & stat.S_IWUSR) and os.access(self.path,
                                                                                 os.W_OK)
        except OSError:
            return False

    def _close_quietly(self) -> None:
        db = getattr(self, "db", None)
        if db is not None:
            db.close()

    def _create(self) -> None:
        """Make a new database whole beside its path, then link it there: no other process
        ever finds the file without its schema (a reader would call it empty). Of processes
        making it at once, the first to link wins and the others open its file; where the
        file system has no hard links, the schema is made in place instead."""
        temporary = self.path.with_name(f".{self.path.name}.{os.urandom(6).hex()}.new")
        self.db = sqlite3.connect(temporary, timeout=self.timeout, isolation_level=None)
        try:
            self._wal()
            self._make_schema()
            self.db.close()  # its log is written into the file, which stays in WAL mode
            # it fails where another process made it first (that one is used), or where the
            # file system has no hard links (made in place by _open)
            with suppress(OSError):
                os.link(temporary, self.path)
        finally:
            self.db.close()
            for suffix in ("", "-wal", "-shm", "-journal"):
                Path(f"{temporary}{suffix}").unlink(missing_ok=True)

    def _marks(self) -> tuple[int, int, set[str], bool]:
        """The file's application id, schema version and tables, and whether it is a store of
        schema 1, read in one transaction: another process may be making the schema."""
        self.db.execute("BEGIN")
        try:
            app_id = self.db.execute("PRAGMA application_id").fetchone()[0]
            version = self.db.execute("PRAGMA user_version").fetchone()[0]
            tables = {r[0] for r in self.db.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
            return app_id, version, tables, app_id == 0 and bool(tables) and self._is_v1(tables)
        finally:
            self.db.execute("COMMIT")

    def _wal(self) -> None:
        """Switch to WAL, waiting (up to the timeout) while another process holds the file:
        SQLite answers "locked" at once here rather than waiting itself."""
        deadline = time.monotonic() + self.timeout
        while True:
            try:
                self.db.execute("PRAGMA journal_mode=WAL")
                return
            except sqlite3.OperationalError as exc:
                if "locked" not in str(exc) or time.monotonic() > deadline:
                    raise
                time.sleep(0.005)

    def _open(self) -> None:
        """Check the file is ours (or empty), migrate an older schema, set up WAL."""
        app_id, version, tables, v1 = self._marks()
        if app_id not in (0, APPLICATION_ID):
            raise TournamentError(f"{self.path}: belongs to another program (SQLite "
                                  f"application_id {app_id:#x}); give another --db")
        if app_id == 0 and tables and not v1:
            shown = ", ".join(sorted(tables)[:5])
            raise TournamentError(f"{self.path}: is not a results database of this tool (its "
                                  f"tables: {shown}); it is left as it is: give another --db")
        if app_id == APPLICATION_ID and version > SCHEMA_VERSION:
            raise TournamentError(f"{self.path}: was written by a newer version of the tool "
                                  f"(schema {version}; this one reads up to {SCHEMA_VERSION})")
        current = app_id == APPLICATION_ID and version == SCHEMA_VERSION
        if self.readonly:
            if not tables:
                raise TournamentError(f"{self.path}: is empty, not a results database")
            return  # an older schema reads as it is: version 2 only added claims
        if not self.path.stat().st_mode & stat.S_IWUSR or not os.access(self.path, os.W_OK):
            raise TournamentError(f"{self.path}: is read-only; matches cannot be stored in it")
        self._wal()
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.execute("PRAGMA foreign_keys=ON")
        if not current:
            self._make_schema()

    def _make_schema(self) -> None:
        """Make the schema, or migrate an older one to it, in one transaction."""
        self.db.execute("BEGIN IMMEDIATE")
        try:
            for statement in filter(str.strip, SCHEMA.split(";")):
                self.db.execute(statement)
            self._add_scores()
            self._add_identity()
            self.db.execute("INSERT OR REPLACE INTO meta VALUES ('schema', ?)",
                            (str(SCHEMA_VERSION),))
            self.db.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            self.db.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            self.db.execute("COMMIT")
        except BaseException:
            if self.db.in_transaction:
                self.db.execute("ROLLBACK")
            raise

    def _add_scores(self) -> None:
        """Schema 3: add the score columns a store of schema 1 or 2 lacks, fill them from each
        match's JSON (once, in the migration's transaction), and index them."""
        columns = {r[1] for r in self.db.execute("PRAGMA table_info(matches)")}
        missing = [c for c in _SCORE_COLUMNS if c not in columns]
        for column in missing:
            self.db.execute(f"ALTER TABLE matches ADD COLUMN {column} {_SCORE_COLUMNS[column]}")
        if missing:
            self.db.create_function("_fingerprint", 5, _fingerprint_of_json, deterministic=True)
            self.db.execute(
                "UPDATE matches SET fingerprint = _fingerprint(status, steps, infiltrations, "
                "interceptions, outcome), "
                "plan_mean_d = json_extract(outcome, '$.planning_mean_s.defender'), "
                "plan_mean_a = json_extract(outcome, '$.planning_mean_s.attacker'), "
                "plan_max_d = json_extract(outcome, '$.planning_max_s.defender'), "
                "plan_max_a = json_extract(outcome, '$.planning_max_s.attacker')")
        self.db.execute(SCORES_INDEX)

    def _add_identity(self) -> None:
        """Schema 4: the identity and reused columns, and the identity's index (matches
        stored before have none: they are never reused)."""
        columns = {r[1] for r in self.db.execute("PRAGMA table_info(matches)")}
        for column, kind in _IDENTITY_COLUMNS.items():
            if column not in columns:
                self.db.execute(f"ALTER TABLE matches ADD COLUMN {column} {kind}")
        self.db.execute(IDENTITY_INDEX)

    def _is_v1(self, tables: set[str]) -> bool:
        """Whether the file is a results database of schema 1 (before files were marked)."""
        if not tables >= _V1_TABLES or tables - _OUR_TABLES:
            return False
        row = self.db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
        columns = {r[1] for r in self.db.execute("PRAGMA table_info(matches)")}
        return row is not None and row[0] == "1" and set(MATCH_COLUMNS) <= columns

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
        """A new run row (or the run of that name another process has just made), its id
        above every run's there is or was (SQLite would give a deleted last run's id again)."""
        self.db.execute(
            "INSERT OR IGNORE INTO runs (id, name, config, versions, total, started) VALUES "
            "(max(coalesce((SELECT MAX(id) FROM runs), 0), coalesce((SELECT CAST(value AS "
            "INTEGER) FROM meta WHERE key = ?), 0)) + 1, ?, ?, ?, ?, ?)",
            (LAST_DELETED, name, json.dumps(config, sort_keys=True), json.dumps(versions),
             total, now()),
        )
        return self.run(name)

    def mark(self, run_id: int) -> list[int]:
        """How many matches the run holds, and the largest of their ids (0 for none): any
        write into it changes one of them."""
        count, last = self.db.execute("SELECT COUNT(*), COALESCE(MAX(id), 0) FROM matches "
                                      "WHERE run_id = ?", (run_id,)).fetchone()
        return [int(count), int(last)]

    def keep_stamp(self, run_id: int, stamp: str) -> None:
        """Keep that every match the run holds now was stored by code of ``code_stamp``
        ``stamp`` (with the run's ``mark``: a later write by other code shows)."""
        self.db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (
            f"{STAMP}{run_id}", json.dumps({"stamp": stamp, "mark": self.mark(run_id)})))

    def stamp(self, run_id: int) -> str | None:
        """The ``code_stamp`` every match of the run was stored by, where that is known and
        nothing wrote into the run since (``keep_stamp``); else None."""
        kept = self._meta_json(f"{STAMP}{run_id}")
        if kept is None or kept.get("mark") != self.mark(run_id):
            return None
        stamp = kept.get("stamp")
        return stamp if isinstance(stamp, str) else None

    def forget_stamp(self, run_id: int) -> None:
        """Drop a run's stamp (other code stores matches in it now): its stored matches are
        then checked against the code one by one."""
        self.db.execute("DELETE FROM meta WHERE key = ?", (f"{STAMP}{run_id}",))

    def finish_run(self, run_id: int) -> None:
        """Mark a run finished (all its matches stored), when it was not already: running a
        finished run again keeps the time it was finished."""
        self.db.execute("UPDATE runs SET finished = ? WHERE id = ? AND finished IS NULL",
                        (now(), run_id))

    def note_stop(self, run_id: int, reason: str | None) -> None:
        """Keep why a league stopped playing a run before its every match (None: it plays
        on, or played them all)."""
        key = f"{STOPPED}{run_id}"
        if reason is None:
            self.db.execute("DELETE FROM meta WHERE key = ?", (key,))
        else:
            self.db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, reason))

    def keep_league(self, run_id: int, answer: dict[str, Any]) -> None:
        """Keep the answer a league gave on its run (``tournament.runs.league.report``), for
        ``show`` and ``report``: its stored matches are the sample it chose, not a round
        robin, and their tables are not its ranking."""
        self.db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                        (f"{LEAGUE}{run_id}", json.dumps(answer)))

    def league_secret(self, run_id: int) -> int:
        """The secret a league orders its run's samples by: made the first time it is asked
        for (by whichever process asks first), the same each later time. Kept in the
        database, which no strategy can read."""
        # here, not at the top: --help stays fast
        import secrets

        key = f"{LEAGUE_ORDER}{run_id}"
        self.db.execute("INSERT OR IGNORE INTO meta VALUES (?, ?)",
                        (key, str(secrets.randbits(63))))
        return int(self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()[0])

    def league_answer(self, run_id: int) -> dict[str, Any] | None:
        """The answer a league last gave on the run, or None: no league played it, or the run
        holds other matches than the answer was given from (``tournament run --resume``
        played it on: its tables are then not the league's sample, nor the answer its)."""
        answer = self._meta_json(f"{LEAGUE}{run_id}")
        if answer is None:
            return None
        stored = self.db.execute("SELECT COUNT(*) FROM matches WHERE run_id = ?",
                                 (run_id,)).fetchone()[0]
        return answer if answer.get("used") == stored else None

    def _run_from_row(self, row: tuple) -> Run:
        stored = self.db.execute("SELECT COUNT(*) FROM matches WHERE run_id = ?",
                                 (row[0],)).fetchone()[0]
        stopped = self.db.execute("SELECT value FROM meta WHERE key = ?",
                                  (f"{STOPPED}{row[0]}",)).fetchone()
        league = self.db.execute("SELECT 1 FROM meta WHERE key = ?",
                                 (f"{LEAGUE}{row[0]}",)).fetchone() is not None
        return Run(row[0], row[1], json.loads(row[2]), json.loads(row[3]), row[4], row[5],
                   row[6], stored, stopped[0] if stopped and not row[6] else None, league)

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
            close = did_you_mean(str(name_or_id), names).strip(" ()")
            raise TournamentError(f"{self.path}: no run {name_or_id!r} ("
                                  + (f"{close}; " if close else "")
                                  + f"runs: {', '.join(names) or 'none'})")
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
        return {tuple(r) for r in rows}

    def claim(self, run_id: int, key: tuple[str, str, str, int]) -> bool:
        """Claim a match for this process before playing it: True if it is ours to play
        (unclaimed, or claimed by a process that is gone, and not stored yet)."""
        return bool(self.claim_many(run_id, [key]))

    def claim_many(self, run_id: int, keys: Iterable[tuple[str, str, str, int]]
                   ) -> list[tuple[str, str, str, int]]:
        """``claim`` of each of ``keys`` in one transaction: the keys that are ours to play."""
        where = "run_id = ? AND arena = ? AND defender = ? AND attacker = ? AND seed_index = ?"
        ours: list[tuple[str, str, str, int]] = []
        self.db.execute("BEGIN IMMEDIATE")
        try:
            for key in keys:
                if self.db.execute(f"SELECT 1 FROM matches WHERE {where}",
                                   (run_id, *key)).fetchone():
                    continue
                row = self.db.execute(f"SELECT owner FROM claims WHERE {where}",
                                      (run_id, *key)).fetchone()
                if row is not None and row[0] != self.owner and _alive(row[0]):
                    continue
                try:
                    self.db.execute("INSERT OR REPLACE INTO claims VALUES (?, ?, ?, ?, ?, ?, ?)",
                                    (run_id, *key, self.owner, now()))
                except sqlite3.IntegrityError as exc:
                    raise self._deleted(run_id, exc) from None
                ours.append(key)
            return ours
        finally:
            self.db.execute("COMMIT")

    def hold_run(self, run_id: int) -> None:
        """Claim the run itself for as long as this process plays it (until
        ``release_claims``), so that ``delete_run`` refuses it also while this process holds
        no match: before its first, or between a league's batches. The claim's key is no
        match's (seed index -1, the owner as its attacker): each player holds its own."""
        try:
            self.db.execute("INSERT OR REPLACE INTO claims VALUES (?, '', '', ?, -1, ?, ?)",
                            (run_id, self.owner, self.owner, now()))
        except sqlite3.IntegrityError as exc:
            raise self._deleted(run_id, exc) from None

    def release_claims(self) -> None:
        """Give up this process's claims on matches it did not finish, and on its runs."""
        self.db.execute("DELETE FROM claims WHERE owner = ?", (self.owner,))

    def add_match(self, run_id: int, row: dict[str, Any], *, keep_record: bool = True) -> bool:
        """Store one finished match in its own transaction (releasing its claim); False if it
        was already stored."""
        return self.add_matches(run_id, [row], keep_record=keep_record) == 1

    def add_matches(self, run_id: int, rows: Iterable[dict[str, Any]], *,
                    keep_record: bool = True) -> int:
        """Store finished matches in one transaction (releasing their claims); how many were
        not stored already."""
        values, keys = [], []
        for row in rows:
            if not isinstance(row["outcome"], StoredJSON):  # not in stored form already
                row = stored_form(row)
            values.append([
                run_id, *[clean(row[c]) if c == "message" and row[c] is not None else row[c]
                          for c in MATCH_COLUMNS],
                _as_json(row["outcome"]), _as_json(row["planning"]),
                _as_json(row["record"]) if keep_record and row.get("record") else None,
                now(), row["fingerprint"], *row["planning_scalars"], row.get("identity") or None])
            keys.append([run_id, row["arena"], row["defender"], row["attacker"],
                         row["seed_index"]])
        if not values:
            return 0
        self.db.execute("BEGIN IMMEDIATE")
        try:
            cursor = self.db.executemany(_INSERT_MATCH, values)
            self.db.executemany("DELETE FROM claims WHERE run_id = ? AND arena = ? AND "
                                "defender = ? AND attacker = ? AND seed_index = ?", keys)
            self.db.execute("COMMIT")
        except sqlite3.IntegrityError as exc:
            self.db.execute("ROLLBACK")
            raise self._deleted(run_id, exc) from None
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        self.inserted[run_id] = self.inserted.get(run_id, 0) + cursor.rowcount
        return cursor.rowcount

    def _deleted(self, run_id: int, exc: sqlite3.IntegrityError) -> Exception:
        """A match or claim the database refused: its run was deleted under this process
        (``tournament delete --force``), or the refusal as it is."""
        if "FOREIGN KEY" not in str(exc) or self.db.execute(
                "SELECT 1 FROM runs WHERE id = ?", (run_id,)).fetchone():
            return exc
        return TournamentError(f"{self.path}: run {run_id} was deleted while it was played "
                               "(tournament delete --force); nothing more is stored")

    def matches(self, run_id: int, *, records: bool = False, details: bool = True,
                reused: bool = False) -> Iterator[dict[str, Any]]:
        """Every stored match of a run, as dicts, one at a time as SQLite reads them (with
        the full record when asked; ``details=False``: the scalar columns only, no JSON
        parsed; ``reused``: with the id of the match each was copied from, or None, as
        ``reused_sources`` gives them, read with the match instead of before the first)."""
        columns = ["id", *MATCH_COLUMNS, "finished"]
        columns += ["outcome", "planning"] if details else []
        columns += ["record"] if records else []
        if reused:
            has = any(r[1] == "reused" for r in self.db.execute("PRAGMA table_info(matches)"))
            columns.append("reused" if has else "NULL")
        rows = self.db.execute(
            f"SELECT {', '.join(columns)} "
            "FROM matches WHERE run_id = ? ORDER BY arena, defender, attacker, seed_index",
            (run_id,),
        )
        for r in rows:
            out = {"id": r[0], **dict(zip(MATCH_COLUMNS, r[1:15], strict=True))}
            if details:
                out["outcome"] = json.loads(r[16])
                out["planning"] = json.loads(r[17])
            out["finished"] = r[15]
            if records:
                record = r[18 if details else 16]
                out["record"] = json.loads(record) if record else None
            if reused:
                out["reused"] = r[-1]
            yield out

    def summary_rows(self, run_id: int) -> Iterator[dict[str, Any]]:
        """Every stored match of a run with only what ``tournament.runs.summary`` reads: the scalar
        columns, each team's mean and largest planning time, and a ``fingerprint``, equal for
        matches whose play was the same (planning times left out). Read from the
        ``matches_scores`` index alone; a store of an older schema opened read-only computes
        the same from each match's JSON in SQLite."""
        for r in self._score_rows(run_id):
            yield dict(zip(_SUMMARY_KEYS, r, strict=True))

    def summary_table(self, run_id: int) -> MatchTable:
        """``summary_rows`` as a ``MatchTable``, made from its columns (no dict per match)
        as ``_score_columns`` reads them. From the score index, the pairings come from one
        row per pairing, with how many matches it has, and the matches' numbers from a
        second query of the same snapshot (no label read per match)."""
        # here, not at the top: listing runs needs neither numpy nor the match table
        import numpy as np

        from tournament.runs.match_table import MatchTable

        if not self._has_scores():
            codes, arrays = _score_columns(self._score_rows(run_id), _SUMMARY_KEYS)
            return MatchTable({}, len(arrays["seed_index"]), codes=codes, arrays=arrays)
        keys = tuple(k for k in _SUMMARY_KEYS if k not in _PAIRING)
        where = "FROM matches INDEXED BY matches_scores WHERE run_id = ?"
        with self._snapshot():
            pairings = self.db.execute(
                f"SELECT arena, defender, attacker, COUNT(*) {where} GROUP BY arena, "
                "defender, attacker ORDER BY arena, defender, attacker", (run_id,)).fetchall()
            codes, arrays = _score_columns(self.db.execute(
                f"SELECT {', '.join(_SCORE_SELECT.get(k, k) for k in keys)} {where} ORDER BY "
                "arena, defender, attacker, seed_index", (run_id,)), keys)
        labels, status = codes["status"]
        codes["status"] = (["normal" if s is None else s for s in labels], status)
        sizes = np.array([p[3] for p in pairings], dtype=np.int64)
        for k, key in enumerate(_PAIRING):
            seen: dict[str, int] = {}
            each = [seen.setdefault(p[k], len(seen)) for p in pairings]
            codes[key] = (list(seen), np.repeat(np.array(each, dtype=np.int64), sizes))
        return MatchTable({}, int(sizes.sum()), codes=codes, arrays=arrays)

    @contextmanager
    def _snapshot(self) -> Iterator[None]:
        """Reads in one transaction, so that they see the same matches (one a run stores
        meanwhile is in all or none of them)."""
        if self.db.in_transaction:
            yield
            return
        self.db.execute("BEGIN")
        try:
            yield
        finally:
            self.db.execute("COMMIT")

    def _score_rows(self, run_id: int) -> Iterator[tuple]:
        order = "WHERE run_id = ? ORDER BY arena, defender, attacker, seed_index"
        if self._has_scores():
            yield from self.db.execute(
                "SELECT arena, defender, attacker, seed_index, status, at_fault, steps, "
                "infiltrations, interceptions, active, plan_mean_d, plan_mean_a, plan_max_d, "
                f"plan_max_a, fingerprint FROM matches INDEXED BY matches_scores {order}",
                (run_id,))
            return
        same = {tuple(r[:3]) for r in self.db.execute(
            "SELECT arena, defender, attacker FROM matches WHERE run_id = ? "
            "GROUP BY arena, defender, attacker HAVING COUNT(DISTINCT status || '|' || "
            "steps || '|' || json_remove(outcome, '$.planning_mean_s', "
            "'$.planning_max_s')) = 1", (run_id,))}
        rows = self.db.execute(
            "SELECT arena, defender, attacker, seed_index, status, at_fault, steps, "
            "infiltrations, interceptions, active, "
            "json_extract(outcome, '$.planning_mean_s.defender'), "
            "json_extract(outcome, '$.planning_mean_s.attacker'), "
            "json_extract(outcome, '$.planning_max_s.defender'), "
            f"json_extract(outcome, '$.planning_max_s.attacker') FROM matches {order}",
            (run_id,))
        for i, r in enumerate(rows, 1):
            yield (*r, 0 if r[:3] in same else i)

    def _has_scores(self) -> bool:
        """Whether the file has schema 3's score index (an older one read as it is has not)."""
        return self.db.execute("SELECT 1 FROM sqlite_master WHERE type = 'index' AND "
                               "name = 'matches_scores'").fetchone() is not None

    def summary_key(self, run_id: int) -> list[int]:
        """What a run's summary depends on: how many matches are stored and the last one."""
        count, last = self.db.execute("SELECT COUNT(*), MAX(id) FROM matches WHERE run_id = ?",
                                      (run_id,)).fetchone()
        return [int(count), int(last or 0)]

    def cached_summary(self, run_id: int, key: list[Any]) -> dict[str, Any] | None:
        """The summary saved for this run under ``key``, if there is one."""
        saved = self._meta_json(f"summary:{run_id}")
        if saved is None:
            return None
        return saved.get("summary") if saved.get("key") == key else None

    def _meta_json(self, key: str) -> dict[str, Any] | None:
        """The JSON object kept under ``key`` in ``meta``; None where there is none, or what
        is there is no JSON object (a cache or answer to do without, never to fail on)."""
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        if row is None:
            return None
        try:
            value = json.loads(row[0])
        except ValueError:
            return None
        return value if isinstance(value, dict) else None

    def save_summary(self, run_id: int, key: list[Any], data: dict[str, Any]) -> bool:
        """Keep a run's summary for the next ``show`` (replaced when ``key`` changes). A store
        opened read-only keeps it too if the file can be written right away (else it does not,
        and says so by returning False): it is a cache, never worth waiting or failing for."""
        row = (f"summary:{run_id}", json.dumps({"key": key, "summary": data}))
        if not self.readonly:
            with self.db:
                self.db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", row)
            return True
        if not self._may_write():
            return False
        try:
            db = sqlite3.connect(self.path, timeout=0.2, isolation_level=None)
            try:
                db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", row)
            finally:
                db.close()
        except sqlite3.Error:
            return False
        return True

    def planning_sample(self, run_id: int, limit: int) -> list[dict[str, Any]]:
        """The per-step planning figures of every k-th stored match of a run (in the order
        they were stored), k the smallest that reads at most ``limit`` matches (all of them in
        a run of at most ``limit``)."""
        count, low, high = self.db.execute(
            "SELECT COUNT(*), MIN(id), MAX(id) FROM matches WHERE run_id = ?",
            (run_id,)).fetchone()
        every = max(1, -(-count // max(limit, 1)))
        if not count:
            chosen = []
        elif high - low + 1 == count:  # ids are unique: they are all of low..high
            chosen = list(range(low, high + 1, every))
        else:  # sorted here: SQLite would sort them in a temporary B-tree
            chosen = sorted(r[0] for r in self.db.execute(
                "SELECT id FROM matches WHERE run_id = ?", (run_id,)))[::every]
        out: list[dict[str, Any]] = []
        for start in range(0, len(chosen), 500):
            batch = chosen[start:start + 500]
            out.extend({"defender": r[0], "attacker": r[1], "planning": json.loads(r[2])}
                       for r in self.db.execute(
                           "SELECT defender, attacker, planning FROM matches WHERE id IN "
                           f"({', '.join('?' * len(batch))}) ORDER BY id", batch))
        return out

    def match_record(self, match_id: int) -> dict[str, Any]:
        """The full match record of one stored match."""
        row = self.db.execute("SELECT record FROM matches WHERE id = ?", (match_id,)).fetchone()
        if row is None:
            raise TournamentError(f"{self.path}: no match {match_id}")
        if row[0] is None:
            raise TournamentError(f"{self.path}: match {match_id} has no record (it failed "
                                  "before one was made)")
        return json.loads(row[0])

    def delete_run(self, run_id: int, force: bool = False) -> int:
        """Delete a run with its matches and claims, in one transaction; the matches deleted.
        A run another live process holds claims in is being played: refused unless ``force``
        (its next match then finds no run to be stored in: no later run takes the id)."""
        self.db.execute("BEGIN IMMEDIATE")
        try:
            owners = {r[0] for r in self.db.execute(
                "SELECT DISTINCT owner FROM claims WHERE run_id = ?", (run_id,))}
            playing = sorted(o for o in owners if o != self.owner and _alive(o))
            if playing and not force:
                name = self.db.execute("SELECT name FROM runs WHERE id = ?",
                                       (run_id,)).fetchone()
                raise TournamentError(
                    f"{self.path}: run {name[0] if name else run_id!r} is being played (by "
                    f"{', '.join(playing)}); stop that first, or delete with --force")
            count = self.db.execute("DELETE FROM matches WHERE run_id = ?", (run_id,)).rowcount
            self.db.execute("DELETE FROM claims WHERE run_id = ?", (run_id,))
            self.db.execute("DELETE FROM meta WHERE key IN (?, ?, ?, ?, ?)",
                            (f"summary:{run_id}", f"{STOPPED}{run_id}", f"{LEAGUE}{run_id}",
                             f"{LEAGUE_ORDER}{run_id}", f"{STAMP}{run_id}"))
            self.db.execute("DELETE FROM runs WHERE id = ?", (run_id,))
            self.db.execute(
                "INSERT OR REPLACE INTO meta VALUES (?, max(?, coalesce((SELECT CAST(value AS "
                "INTEGER) FROM meta WHERE key = ?), 0)))", (LAST_DELETED, run_id, LAST_DELETED))
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        return count

    # -- reuse by identity ---------------------------------------------------------------

    def pairing_samples(self, run_id: int) -> list[tuple[str, str, str, int, str]]:
        """One stored match of each pairing of a run on each arena (an arena's change changes
        only its own matches) that has an identity and a result of its strategies (the first
        stored): (arena, defender, attacker, seed index, identity)."""
        skip = ", ".join(f"'{s}'" for s in NOT_REUSED)
        return [tuple(r) for r in self.db.execute(
            "SELECT arena, defender, attacker, seed_index, identity FROM matches WHERE id IN "
            "(SELECT MIN(id) FROM matches WHERE run_id = ? AND identity IS NOT NULL AND status "
            f"NOT IN ({skip}) GROUP BY arena, defender, attacker)", (run_id,))]

    def stored_identities(self, identities: Iterable[str]) -> dict[str, int]:
        """Of these match identities, those of a match stored in any run of the database
        with a result of its strategies: identity -> the id of the first such match."""
        out: dict[str, int] = {}
        wanted = list(identities)
        skip = ", ".join(f"'{s}'" for s in NOT_REUSED)
        for start in range(0, len(wanted), 500):
            batch = wanted[start:start + 500]
            out.update(self.db.execute(
                f"SELECT identity, MIN(id) FROM matches WHERE identity IN "
                f"({', '.join('?' * len(batch))}) AND status NOT IN ({skip}) GROUP BY identity",
                batch))
        return out

    def reuse_matches(self, run_id: int,
                      copies: Iterable[tuple[int, tuple[str, str, str, int]]]) -> int:
        """Store stored matches in a run as its own, in one transaction: each (id of the
        match, the run's key for it) is a copy of that row under the run's labels, with
        ``reused`` naming where it came from; the number copied (one stored in the run
        already is left as it is)."""
        own = ("id", "run_id", "arena", "defender", "attacker", "seed_index", "reused")
        columns = [r[1] for r in self.db.execute("PRAGMA table_info(matches)")
                   if r[1] not in own]
        statement = (f"INSERT OR IGNORE INTO matches (run_id, arena, defender, attacker, "
                     f"seed_index, reused, {', '.join(columns)}) SELECT ?, ?, ?, ?, ?, id, "
                     f"{', '.join(columns)} FROM matches WHERE id = ?")
        count = 0
        self.db.execute("BEGIN IMMEDIATE")
        try:
            for source, key in copies:
                count += self.db.execute(statement, (run_id, *key, source)).rowcount
            self.db.execute("COMMIT")
        except sqlite3.IntegrityError as exc:
            self.db.execute("ROLLBACK")
            raise self._deleted(run_id, exc) from None
        except BaseException:
            self.db.execute("ROLLBACK")
            raise
        self.inserted[run_id] = self.inserted.get(run_id, 0) + count
        return count

    def reused_sources(self, run_id: int) -> dict[int, int]:
        """Of a run's matches copied from another run's (reused by identity): match id ->
        the id of the match it was copied from (empty for a store older than schema 4)."""
        columns = {r[1] for r in self.db.execute("PRAGMA table_info(matches)")}
        if "reused" not in columns:
            return {}
        return dict(self.db.execute("SELECT id, reused FROM matches WHERE run_id = ? AND "
                                    "reused IS NOT NULL", (run_id,)))

    def match_infiltrations(self, ids: Iterable[int]) -> dict[int, int]:
        """The infiltrations of stored matches, by id, as scored (the forfeit rule applied to
        a match a defender's fault ended, for stores older than the rule)."""
        out: dict[int, int] = {}
        wanted = list(ids)
        for start in range(0, len(wanted), 500):
            batch = wanted[start:start + 500]
            out.update(self.db.execute(
                f"SELECT id, infiltrations + CASE WHEN at_fault = 'defender' THEN active "
                f"ELSE 0 END FROM matches WHERE id IN "
                f"({', '.join('?' * len(batch))})", batch))
        return out

    def match_scores(self, ids: Iterable[int]) -> dict[int, tuple[int, int | None]]:
        """The infiltrations (as ``match_infiltrations`` scores them) and play fingerprint
        (None when not stored) of stored matches, by id."""
        out: dict[int, tuple[int, int | None]] = {}
        wanted = list(ids)
        for start in range(0, len(wanted), 500):
            batch = wanted[start:start + 500]
            out.update((i, (v, f)) for i, v, f in self.db.execute(
                f"SELECT id, infiltrations + CASE WHEN at_fault = 'defender' THEN active "
                f"ELSE 0 END, fingerprint FROM matches WHERE id IN "
                f"({', '.join('?' * len(batch))})", batch))
        return out

    def integrity(self) -> str:
        """SQLite's own integrity check ("ok" when the file is sound)."""
        return self.db.execute("PRAGMA integrity_check").fetchone()[0]


def store_error(path: Path, exc: sqlite3.Error) -> TournamentError:
    """A database error as one clear line naming the file."""
    text = str(exc)
    if "locked" in text or "busy" in text:
        return TournamentError(f"{path}: is locked by another process: {text}")
    if "readonly" in text or "read-only" in text:
        return TournamentError(f"{path}: is read-only; matches cannot be stored in it")
    if isinstance(exc, sqlite3.DatabaseError) and ("not a database" in text
                                                   or "malformed" in text):
        return TournamentError(f"{path}: is not a results database (or is damaged): {text}")
    return TournamentError(f"{path}: database error: {text}")
