"""Matches claimed and stored a block at a time: a transaction a block rather than two a
match, which is most of what storing a match costs (a commit costs more than an insert).

A block in hand is small and short-lived: at most ``CLAIM_BLOCK`` matches claimed ahead of
play (few, so that processes sharing a run finish together), and finished matches held at
most ``BLOCK`` matches or ``EVERY`` seconds before they are stored (the process pool and
Dask ask ``MatchWriter.due`` while their matches play; serially, in tests, a finished match
waits for the next to finish). Whatever stops the run (Ctrl-C, SIGTERM, a fault of the tool)
stores the finished ones first, and a block the database did not take stays kept for that;
only a process killed outright loses its unstored ones, which its next run plays again
(their claims die with it)."""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import suppress
from typing import Any, TypeVar

from tournament.runs.store import Store

BLOCK = 16
"""Finished matches stored in one transaction."""

CLAIM_BLOCK = 4
"""Matches claimed in one transaction (a claim writes a short row: a few a transaction
already cost little more than one)."""

EVERY = 1.0
"""Seconds a finished match waits at most to be stored."""

T = TypeVar("T")


def claimed(store: Store, run_id: int, items: Iterable[T],
            key: Callable[[T], tuple[str, str, str, int]]) -> Iterator[T]:
    """The items whose matches (``key``) this process claims, claimed ``CLAIM_BLOCK`` at a
    time as they are taken; those stored or claimed by another live process are left out."""
    items = iter(items)
    while block := list(itertools.islice(items, CLAIM_BLOCK)):
        ours = set(store.claim_many(run_id, [key(item) for item in block]))
        yield from (item for item in block if key(item) in ours)


class MatchWriter:
    """Finished matches of a run, stored ``BLOCK`` at a time or after ``EVERY`` seconds,
    and all of them when the block ``with`` it ends, however it ends."""

    def __init__(self, store: Store, run_id: int) -> None:
        self.store, self.run_id = store, run_id
        self.rows: list[dict[str, Any]] = []
        self.since = 0.0

    def add(self, row: dict[str, Any]) -> None:
        """Keep a finished match's row to store; store the block when it is full or due."""
        if not self.rows:
            self.since = time.monotonic()
        self.rows.append(row)
        if len(self.rows) >= BLOCK or time.monotonic() - self.since >= EVERY:
            self.flush()

    def flush(self) -> None:
        """Store the rows kept; they stay kept until the database has taken them (a block
        stored twice is stored once: the insert ignores what is there)."""
        if self.rows:
            self.store.add_matches(self.run_id, self.rows)
        self.rows = []

    def due(self) -> None:
        """Store the rows kept if the oldest has waited ``EVERY`` seconds (called while the
        matches play, so that a finished one does not wait for the next to finish)."""
        if self.rows and time.monotonic() - self.since >= EVERY:
            self.flush()

    def __enter__(self) -> MatchWriter:
        return self

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None:
        if kind is not None and issubclass(kind, Exception):
            with suppress(Exception):  # the error that stopped the run is the one to see
                self.flush()
        else:
            self.flush()  # on Ctrl-C too: every finished match is kept
