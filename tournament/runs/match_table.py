"""A run's matches as columns, so that summaries group, count and resample them with numpy
instead of looping over 100,000 dicts."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from tournament.arrays import unique_ints

TEAMS = ("defender", "attacker")


def play_fingerprint(m: dict[str, Any]) -> int:
    """A signed 64-bit hash of what a match's play produced (status, steps, scores and
    outcome, planning times left out): equal for identical matches."""
    outcome = {k: v for k, v in m.get("outcome", {}).items() if not k.startswith("planning")}
    text = json.dumps([m["status"], int(m["steps"]), int(m["infiltrations"]),
                       int(m["interceptions"]), outcome], sort_keys=True)
    return int.from_bytes(hashlib.blake2b(text.encode(), digest_size=8).digest(), "big",
                          signed=True)


def play_key(m: dict[str, Any]) -> Any:
    """``play_fingerprint``, or the store's own ``fingerprint`` when the match carries one."""
    return m["fingerprint"] if "fingerprint" in m else play_fingerprint(m)


def _planning_scalar(m: dict[str, Any], kind: str, team: str) -> float | None:
    key = f"planning_{kind}_s_{team}"
    if key in m:
        return m[key]
    return (m.get("outcome", {}).get(f"planning_{kind}_s") or {}).get(team)


class MatchTable:
    """Matches as columns, each read from the rows once when first asked for (or given whole
    by the store, as lists or as arrays); labels coded as integers in order of first
    appearance (which the store may give already coded)."""

    def __init__(self, columns: Mapping[str, Sequence[Any]], size: int,
                 rows: list[dict[str, Any]] | None = None,
                 codes: Mapping[str, tuple[list[Any], np.ndarray]] | None = None,
                 arrays: Mapping[str, np.ndarray] | None = None) -> None:
        self.size = size
        self.rows = rows
        self._columns: dict[str, Sequence[Any]] = dict(columns)
        self._codes: dict[str, tuple[list[Any], np.ndarray]] = dict(codes or {})
        self._arrays: dict[str, np.ndarray] = dict(arrays or {})
        """Numeric fields as arrays: int64, float64 with NaN for None, or object."""
        self._values: dict[str, np.ndarray] = {}
        self._names = list(dict.fromkeys([*self._columns, *self._arrays, *self._codes]))

    @classmethod
    def of(cls, matches: MatchTable | Iterable[dict[str, Any]]) -> MatchTable:
        """``matches`` as a table (itself if it is one)."""
        if isinstance(matches, MatchTable):
            return matches
        rows = list(matches)
        return cls({}, len(rows), rows)

    def column(self, name: str) -> Sequence[Any]:
        """One field of every match, in order."""
        if name not in self._columns:
            rows = self.rows or []
            if name in self._arrays:
                self._columns[name] = _listed(self._arrays[name])
            elif name in self._codes:
                labels, codes = self._codes[name]
                self._columns[name] = list(map(labels.__getitem__, codes.tolist()))
            elif name == "fingerprint":
                self._columns[name] = [play_key(m) for m in rows]
            elif name.startswith(("planning_mean_s_", "planning_max_s_")):
                kind, team = name.removeprefix("planning_").split("_s_")
                self._columns[name] = [_planning_scalar(m, kind, team) for m in rows]
            else:
                self._columns[name] = [m[name] for m in rows]
        return self._columns[name]

    def dicts(self) -> list[dict[str, Any]]:
        """The matches as dicts (the rows it was made of, or one dict of its columns each)."""
        if self.rows is None:
            self.rows = [dict(zip(self._names, values, strict=True)) for values in
                         zip(*(self.column(n) for n in self._names), strict=True)]
        return self.rows

    def codes(self, name: str) -> tuple[list[Any], np.ndarray]:
        """A field's distinct values in order of first appearance, and each match's index
        into them."""
        if name not in self._codes:
            array = self._arrays.get(name)
            if array is not None and array.dtype.kind == "i":
                distinct, codes = first_code_order(array)
                self._codes[name] = (distinct.tolist(), codes)
                return self._codes[name]
            index: dict[Any, int] = {}
            codes = np.fromiter((index.setdefault(v, len(index)) for v in self.column(name)),
                                dtype=np.int64, count=self.size)
            self._codes[name] = (list(index), codes)
        return self._codes[name]

    def values(self, name: str) -> np.ndarray:
        """A numeric field as float64 (NaN where it is None)."""
        if name not in self._values:
            array = self._arrays.get(name)
            if array is not None and array.dtype.kind in "if":
                self._values[name] = array.astype(np.float64)
                return self._values[name]
            column = self.column(name)
            self._values[name] = np.array([np.nan if v is None else v for v in column],
                                          dtype=np.float64) if None in column else (
                np.asarray(column, dtype=np.float64))
        return self._values[name]

    def seeds(self) -> np.ndarray:
        """Each match's seed index."""
        return self.values("seed_index").astype(np.int64)

    def subset(self, keep: np.ndarray, arrays: Mapping[str, np.ndarray]) -> MatchTable:
        """The matches ``keep`` (indices, in order) as a table of columns, with ``arrays``
        (over those matches) in place of the fields they name; labels stay coded, in order of
        first appearance among the matches kept."""
        whole = len(keep) == self.size
        own = {name: array if whole else array[keep] for name, array in self._arrays.items()}
        codes = {name: coded if whole else _recoded(*coded, keep)
                 for name, coded in self._codes.items() if name not in arrays}
        derived = own.keys() | codes.keys() | arrays.keys()
        columns = {name: column if whole else [column[i] for i in keep.tolist()]
                   for name, column in self._columns.items() if name not in derived}
        return MatchTable(columns, len(keep), codes=codes, arrays={**own, **arrays})


def _listed(array: np.ndarray) -> list[Any]:
    """An array's values as Python objects, None where a float one is NaN (SQLite stores no
    NaN: it was NULL)."""
    values = array.tolist()
    if array.dtype.kind == "f" and np.isnan(array).any():
        return [None if v != v else v for v in values]
    return values


def _recoded(labels: list[Any], codes: np.ndarray, keep: np.ndarray
             ) -> tuple[list[Any], np.ndarray]:
    """Coded labels of the matches ``keep``, renumbered in order of first appearance among
    them."""
    distinct, index = first_code_order(codes[keep])
    return [labels[i] for i in distinct.tolist()], index


def groups(keys: Sequence[np.ndarray], rows: np.ndarray | None = None
           ) -> tuple[np.ndarray, list[np.ndarray]]:
    """Of ``rows`` (all by default, in their order): the distinct tuples of ``keys`` (code
    arrays over all matches), in order of first appearance, as an array (groups, len(keys)),
    and each group's rows, in order."""
    size = len(keys[0])
    rows = np.arange(size) if rows is None else np.asarray(rows, dtype=np.int64)
    if len(rows) == 0:
        return np.zeros((0, len(keys)), dtype=np.int64), []
    flat = np.zeros(len(rows), dtype=np.int64)
    for k in keys:
        flat = flat * (int(k.max(initial=0)) + 1) + k[rows]
    order = np.argsort(flat, kind="stable")  # positions in ``rows``, grouped, each in order
    ordered = flat[order]
    starts = np.flatnonzero(np.r_[True, ordered[1:] != ordered[:-1]])
    members = np.split(order, starts[1:])
    firsts = np.array([m[0] for m in members])
    group_rows = [rows[members[i]] for i in np.argsort(firsts, kind="stable")]
    heads = np.array([g[0] for g in group_rows])
    return np.stack([k[heads] for k in keys], axis=1), group_rows


def first_code_order(codes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct values of ``codes`` in order of first appearance, and each entry's index
    into them."""
    distinct, first, inverse = np.unique(codes, return_index=True, return_inverse=True)
    rank = np.empty(len(distinct), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(distinct))
    ordered = np.empty_like(distinct)
    ordered[rank] = distinct
    return ordered, rank[inverse]


def sorted_codes(labels: list[Any], codes: np.ndarray) -> tuple[list[Any], np.ndarray]:
    """Labels sorted, and ``codes`` renumbered to index them."""
    order = sorted(range(len(labels)), key=labels.__getitem__)
    rank = np.empty(len(labels), dtype=np.int64)
    rank[order] = np.arange(len(labels))
    return [labels[i] for i in order], rank[codes] if len(labels) else codes


def sorted_ints(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The distinct integers of ``values`` sorted, and each value's index into them."""
    distinct = unique_ints(values)
    return distinct, np.searchsorted(distinct, values)


def abnormal(table: MatchTable) -> np.ndarray:
    """Which matches did not end normally."""
    statuses, status = table.codes("status")
    return ~np.isin(status, [i for i, s in enumerate(statuses) if s == "normal"])


def scored(matches: MatchTable | Iterable[dict[str, Any]]) -> MatchTable:
    """The matches as scored: the forfeit rule (``tournament.game.record.FORFEIT_RULE``) applied
    to every match a team's fault ended (idempotent: records already carry it, older stores
    did not), and the tool's own failures (an abnormal end with nobody at fault: a match
    that could not start, a worker that died) left out, for they say nothing of either team."""
    table = MatchTable.of(matches)
    if getattr(table, "scored", False):
        return table
    if table.rows is not None:
        rows = [_scored_row(m) for m in table.rows
                if m.get("status", "normal") == "normal" or m.get("at_fault") is not None]
        out = MatchTable({}, len(rows), rows)
    else:
        faults, fault = table.codes("at_fault")
        blame = np.array([*faults, None], dtype=object)[fault]
        active = table.values("active")
        d_fault, a_fault = blame == "defender", blame == "attacker"
        values = {"infiltrations": table.values("infiltrations") + np.where(d_fault, active, 0),
                  "interceptions": table.values("interceptions") + np.where(a_fault, active, 0),
                  "active": np.where(d_fault | a_fault, 0, active)}
        keep = np.flatnonzero(~(abnormal(table) & (blame == None)))  # noqa: E711
        out = table.subset(keep, {k: values[k][keep].astype(np.int64) for k in _SCORES})
    out.scored = True  # type: ignore[attr-defined]
    return out


_SCORES = ("infiltrations", "interceptions", "active")


def _scored_row(m: dict[str, Any]) -> dict[str, Any]:
    fault = m.get("at_fault")
    if fault not in ("defender", "attacker") or not m.get("active"):
        return m
    from_active = {"defender": "infiltrations", "attacker": "interceptions"}[fault]
    return {**m, from_active: m[from_active] + m["active"], "active": 0}
