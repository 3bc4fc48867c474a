"""Enemy predictors: the occupancy of each enemy unit over the horizon (thesis section 3.3.2).

A predictor turns what a planner knows (enemy positions now and one step earlier, its own
units' positions) into an array ``(horizon, units, sectors)``: the probability of each enemy
unit being at each sector after 1..horizon stages. Predictors built on a feedback matrix give,
per stage and unit, an ``Operator`` (the sparse matrix ``I + B G``), and ``propagate`` applies
them with sparse matrix products, one block per unit (4.31), never a dense matrix power.
"""

from __future__ import annotations

import itertools
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sp

from tournament.arrays import unique_ints
from tournament.errors import TournamentError
from tournament.game.arena import Arena
from tournament.game.team import Team
from tournament.params import Configurable

DENSE_LIMIT = 2048
"""Up to this many sectors distributions are propagated as dense vectors, above as sparse."""
PUSH_CACHE_BYTES = 64 * 2**20
"""The most memory the kept pushes from single sectors (``Operator.pushes``) may hold in one
process, all operators together; the least recently used are dropped first."""


class PredictionError(TournamentError):
    """A predictor cannot predict from what it was given."""


@dataclass(frozen=True)
class Situation:
    """What a predictor is told about the moment it predicts from."""

    enemy: np.ndarray
    """Sectors of the enemy units to predict (usually the active ones)."""
    enemy_team: Team = Team.ATTACKER
    """The team being predicted (its rules limit the moves)."""
    enemy_prev: np.ndarray | None = None
    """Their sectors one step earlier (velocity-based predictors); None: not known."""
    own: np.ndarray | None = None
    """The predicting team's active units (predictors that model the enemy's reaction)."""
    units: np.ndarray | None = None
    """Index of each predicted unit among the enemy's units (for ``oracle``)."""
    oracle: Callable[[int], np.ndarray | None] | None = None
    """The enemy's own plan: ``oracle(h)`` gives its units' next h sectors, shape (h, units)."""


@dataclass(frozen=True, eq=False)
class Operator:
    """One stage of prediction for one unit, from its transition kernel P (sector x sector).

    ``x[t + 1] = matrix @ x[t]`` with ``matrix = P.T``, the thesis's I + B G.
    """

    kernel: sp.csr_matrix
    key: Hashable | None = None
    """Identifies a cacheable operator (per arena); None for one built for a single call."""
    transposed: sp.csr_matrix | None = None
    """``kernel.T`` as CSR, where its builder has it already (else made on first use)."""

    @cached_property
    def matrix(self) -> sp.csr_matrix:
        """I + B G, as CSR."""
        return self.kernel.T.tocsr() if self.transposed is None else self.transposed

    @cached_property
    def _token(self) -> int:
        return next(_TOKENS)  # unlike id(), never reused by a later operator

    def pushes(self, sectors: np.ndarray, horizon: int) -> np.ndarray:
        """(len(sectors), horizon, n): x[1..horizon] of a unit starting at each sector, this
        operator applied at every stage. Each sector's rows are kept (within
        ``PUSH_CACHE_BYTES``), so a cached operator's prediction from a sector seen recently
        is a lookup; the sectors not kept (or kept for fewer stages) are
        pushed together, as ``propagate`` pushes units, and the values are the same."""
        sectors = np.asarray(sectors, dtype=np.int64)
        got = [_KEPT.get((self._token, "dense", s)) for s in sectors.tolist()]
        missing = unique_ints(sectors[[g is None or len(g) < horizon for g in got]])
        if len(missing):
            rows = np.ascontiguousarray(
                _dense_push([self.matrix] * horizon, missing).transpose(2, 0, 1))
            for j, s in enumerate(missing.tolist()):
                _KEPT.put((self._token, "dense", s), rows[j])
            fresh = dict(zip(missing.tolist(), rows, strict=True))
            got = [fresh.get(s, g) for s, g in zip(sectors.tolist(), got, strict=True)]
        if not got:
            return np.zeros((0, horizon, self.kernel.shape[0]))
        return np.stack([g[:horizon] for g in got])

    def sparse_pushes(self, sectors: np.ndarray,
                      horizon: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """``pushes`` for large arenas: per sector, (t * n + sector, probability) of every
        sector its unit may be in at stages t = 0..horizon - 1 (x[t + 1]), stage by stage,
        sectors sorted; kept like ``pushes``, the ones not kept pushed together as the
        sparse propagation pushes units."""
        sectors = np.asarray(sectors, dtype=np.int64)
        got = [_KEPT.get((self._token, "sparse", s)) for s in sectors.tolist()]
        missing = unique_ints(sectors[[g is None or len(g[2]) <= horizon for g in got]])
        if len(missing):
            fresh = self._sparse_push(missing, horizon)
            for s, entry in fresh.items():
                _KEPT.put((self._token, "sparse", s), entry)
            got = [fresh.get(s, g) for s, g in zip(sectors.tolist(), got, strict=True)]
        return [(key[: ends[horizon]], prob[: ends[horizon]]) for key, prob, ends in got]

    def _sparse_push(self, sectors: np.ndarray,
                     horizon: int) -> dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        n, k = self.kernel.shape[0], len(sectors)
        parts: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in range(k)]
        stages = _sparse_push([self.kernel] * horizon, np.arange(k), sectors)
        for t, (key, prob) in enumerate(stages):
            unit, where = key // n, key % n
            bounds = np.searchsorted(unit, np.arange(k + 1))
            for j in range(k):
                lo, hi = bounds[j], bounds[j + 1]
                parts[j].append((where[lo:hi] + t * n, prob[lo:hi]))
        out = {}
        for j, s in enumerate(sectors.tolist()):
            ends = np.concatenate([[0], np.cumsum([len(a) for a, _ in parts[j]])])
            out[s] = (np.concatenate([a for a, _ in parts[j]]),
                      np.concatenate([b for _, b in parts[j]]), ends)
        return out


class _PushCache:
    """Kept pushes by (operator, kind, start sector), least recently used dropped first past
    ``PUSH_CACHE_BYTES``; operators are shared through the arena's cache, so what is kept is
    read-only."""

    def __init__(self) -> None:
        self.entries: OrderedDict[tuple, Any] = OrderedDict()
        self.bytes = 0

    def get(self, key: tuple) -> Any:
        """The entry of ``key`` (now the most recently used), or None."""
        entry = self.entries.get(key)
        if entry is not None:
            self.entries.move_to_end(key)
        return entry

    def put(self, key: tuple, entry: Any) -> Any:
        """Keep ``entry`` for ``key`` (replacing any), made unwritable, and return it."""
        for array in entry if isinstance(entry, tuple) else (entry,):
            array.setflags(write=False)
        self._drop(key)
        self.entries[key] = entry
        self.bytes += _nbytes(entry)
        while len(self.entries) > 1 and self.bytes > PUSH_CACHE_BYTES:
            self._drop(next(iter(self.entries)))
        return entry

    def _drop(self, key: tuple) -> None:
        old = self.entries.pop(key, None)
        if old is not None:
            self.bytes -= _nbytes(old)


def _nbytes(entry: Any) -> int:
    return sum(a.nbytes for a in entry) if isinstance(entry, tuple) else entry.nbytes


_KEPT = _PushCache()
_TOKENS = itertools.count()


def cached_operator(arena: Arena, key: Hashable, kernel: Callable[[], sp.csr_matrix]) -> Operator:
    """An operator built once per arena and key."""
    return arena.cached(("operator", key), lambda: Operator(kernel().tocsr(), key))


Schedule = list[list[Operator]]
"""``schedule[t][j]``: the operator taking unit j from stage t to stage t + 1."""


class Predictor(Configurable):
    """Base class of every enemy predictor.

    A subclass sets ``name``, ``teams`` (the enemy teams it can predict) and a docstring that
    cites its thesis section and equation, and implements ``schedule`` (feedback-matrix
    predictors) or overrides ``predict`` (anything else).
    """

    teams: ClassVar[tuple[Team, ...]] = (Team.ATTACKER, Team.DEFENDER)
    needs_oracle: ClassVar[bool] = False
    """True for predictors that read ``Situation.oracle`` (the enemy's script): the strategy
    using one must be granted the oracle."""

    def schedule(self, arena: Arena, situation: Situation, horizon: int) -> Schedule:
        """The operators of every stage and unit."""
        raise PredictionError(f"predictor {self.label!r} has no feedback matrix")

    def predict(self, arena: Arena, situation: Situation, horizon: int) -> np.ndarray:
        """Occupancy of each unit at stages 1..horizon: shape (horizon, units, sectors)."""
        self.check(arena, situation, horizon)
        return propagate(arena, self.schedule(arena, situation, horizon), situation.enemy)

    def predict_total(self, arena: Arena, situation: Situation, horizon: int) -> np.ndarray:
        """The predicted units' occupancy summed over units, stages 1..horizon: shape
        (horizon, sectors), what an aggregate planner reads; on large arenas it is built
        without the per-unit array."""
        if type(self).predict is not Predictor.predict:  # a predictor of its own kind
            return self.predict(arena, situation, horizon).sum(axis=1)
        self.check(arena, situation, horizon)
        return propagate(arena, self.schedule(arena, situation, horizon), situation.enemy,
                         total=True)

    def check(self, arena: Arena, situation: Situation, horizon: int) -> None:
        """Refuse a situation this predictor cannot handle, with a clear message."""
        if situation.enemy_team not in self.teams:
            sides = " or ".join(f"{t.value}s" for t in self.teams)
            raise PredictionError(
                f"predictor {self.label!r} predicts {sides}, not {situation.enemy_team.value}s"
            )
        if horizon < 1:
            raise PredictionError(f"horizon must be at least 1, not {horizon}")
        enemy = np.asarray(situation.enemy)
        if enemy.ndim != 1 or ((enemy < 0) | (enemy >= arena.n_sectors)).any():
            raise PredictionError(f"enemy positions {enemy.tolist()} are not sectors of "
                                  f"{arena.name!r}")
        if situation.enemy_prev is not None and len(situation.enemy_prev) != len(enemy):
            raise PredictionError("enemy_prev must give one sector per predicted unit")


def _rows(kernel: sp.csr_matrix, sector: np.ndarray,
          prob: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernel rows of ``sector``, each scaled by its ``prob``: (column, value) of every
    entry, and how many entries each row has."""
    indptr = kernel.indptr
    lo = indptr[sector].astype(np.int64)
    count = indptr[sector + 1] - lo
    pos = np.repeat(lo - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
    return kernel.indices[pos], kernel.data[pos] * np.repeat(prob, count), count


def _push(kernel: sp.csr_matrix, unit: np.ndarray, sector: np.ndarray, prob: np.ndarray,
          n: int) -> tuple[np.ndarray, np.ndarray]:
    """One stage of sparse distributions (unit, sector, probability) through a kernel whose
    rows are the sectors moved from: the slots (unit * n + sector) the new mass covers,
    sorted, and the mass at each; the cost follows the covered slots, not the arena."""
    dest, weight, count = _rows(kernel, sector, prob)
    key = np.repeat(unit, count) * n + dest
    order = np.argsort(key, kind="stable")
    key = key[order]
    first = np.empty(len(key), dtype=bool)
    first[0] = True
    np.not_equal(key[1:], key[:-1], out=first[1:])
    begins = np.flatnonzero(first)
    return key[begins], np.add.reduceat(weight[order], begins)


def _dense_push(matrices: list[sp.csr_matrix], start: np.ndarray) -> np.ndarray:
    """(stages, n, units): each unit's one-hot ``start`` taken through ``matrices[t]`` in
    turn, the units as columns of one matrix product per stage."""
    n, k = matrices[0].shape[0], len(start)
    y = np.zeros((n, k))
    y[start, np.arange(k)] = 1.0
    out = np.empty((len(matrices), n, k))
    for t, matrix in enumerate(matrices):
        y = matrix @ y
        out[t] = y
    return out


def _sparse_push(kernels: list[sp.csr_matrix], unit: np.ndarray,
                 start: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per stage, (unit * n + sector, probability) of each ``unit``'s distribution, pushed
    from its one-hot ``start`` through ``kernels[t]`` in turn in row form (``_push``)."""
    n = kernels[0].shape[0]
    sector, prob = start, np.ones(len(start))
    out = []
    for kernel in kernels:
        where, prob = _push(kernel, unit, sector, prob, n)
        unit, sector = where // n, where % n
        out.append((where, prob))
    return out


def propagate(arena: Arena, schedule: Schedule, start: np.ndarray, *,
              total: bool = False) -> np.ndarray:
    """Push each unit's one-hot start through its operators: (horizon, units, sectors), or
    with ``total`` the sum over units, (horizon, sectors).

    Units whose operators are the same objects at every stage are propagated together as
    one block (a sparse matrix times a matrix of columns; with ``total``, the operators being
    linear, the block's summed distribution alone); on large arenas the distributions are
    kept sparse, since after t stages they cover only sectors within t moves. Where that one
    operator is a cached one (``Operator.key``), each unit's distributions are looked up
    (``Operator.pushes``, or ``sparse_pushes`` on large arenas) and a total is their sum.
    """
    start = np.asarray(start, dtype=np.int64)
    horizon, units, n = len(schedule), len(start), arena.n_sectors
    out = np.zeros((horizon, n) if total else (horizon, units, n))
    if units == 0:
        return out
    groups: dict[tuple[int, ...], list[int]] = {}
    for j in range(units):
        groups.setdefault(tuple(id(schedule[t][j]) for t in range(horizon)), []).append(j)
    for cols in groups.values():
        op = schedule[0][cols[0]]
        cached = op.key is not None and all(schedule[t][cols[0]] is op for t in range(horizon))
        if cached and n <= DENSE_LIMIT:
            pushed = op.pushes(start[cols], horizon)
            if total:
                out += pushed.sum(axis=0)
            else:
                out[:, cols, :] = pushed.transpose(1, 0, 2)
        elif cached:
            flat = out.reshape(-1) if total else out.reshape(horizon, -1)
            for j, (key, prob) in zip(cols, op.sparse_pushes(start[cols], horizon), strict=True):
                if total:
                    flat[key] += prob
                else:
                    t = key // n
                    flat[t, j * n + key - t * n] = prob
        elif n <= DENSE_LIMIT and total:  # the operators are linear: push the block's sum
            y = np.bincount(start[cols], minlength=n).astype(np.float64)
            for t in range(horizon):
                y = schedule[t][cols[0]].matrix @ y
                out[t] += y
        elif n <= DENSE_LIMIT:
            matrices = [schedule[t][cols[0]].matrix for t in range(horizon)]
            out[:, cols, :] = _dense_push(matrices, start[cols]).transpose(0, 2, 1)
        elif total:
            # Row form, x[t + 1]^T = x[t]^T P, the block's summed distribution kept as the
            # sectors it covers: a stage gathers the kernel rows of those sectors and adds them
            # into the stage's (dense) row of the output.
            sector = unique_ints(start[cols])
            prob = np.bincount(start[cols], minlength=n)[sector].astype(np.float64)
            for t in range(horizon):
                kernel = schedule[t][cols[0]].kernel
                dest, weight, _ = _rows(kernel, sector, prob)
                row = np.bincount(dest, weights=weight, minlength=n)
                out[t] += row
                sector = unique_ints(dest)
                prob = row[sector]
        else:
            # Row form as above, each unit's distribution kept apart: the cost follows the
            # covered sectors, not what the arena holds.
            flat = out.reshape(horizon, -1)
            kernels = [schedule[t][cols[0]].kernel for t in range(horizon)]
            for t, (where, prob) in enumerate(
                    _sparse_push(kernels, np.asarray(cols, dtype=np.int64), start[cols])):
                flat[t, where] += prob
    return out
