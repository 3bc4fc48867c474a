"""Stochastic feedback laws of the enemy (thesis section 4.5) as sparse transition kernels.

A kernel ``P`` is a sparse sector x sector matrix: ``P[s_i, s_k]`` is the probability that an
enemy unit at ``s_i`` moves to ``s_k`` in one stage (``s_k = s_i``: it stays). Its transpose
is the thesis's ``I + B G`` of (3.26)/(4.30), so occupancies propagate as
``x[t + 1] = P.T @ x[t]``; ``feedback_matrix`` gives G itself, arc-indexed as in (4.37).

Moves follow the rules of the team being predicted: no unit enters an obstacle, defenders
never enter the DZ, and an attacker in the DZ has infiltrated and stays (its row is a
self-loop). Rows of sectors no unit of that team can stand on (obstacles; the DZ for
defenders) are self-loops too, so every row is a distribution and no mass ever reaches them.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import scipy.sparse as sp

from tournament.game.arena import Arena
from tournament.game.team import Team
from tournament.sealed import readonly

VELOCITY_PROBABILITIES = (0.0, 1.0 / 12.0, 1.0 / 4.0)
"""(4.54): probability of a move whose inner product with the last move is < 0, = 0, > 0."""


def moves(arena: Arena, team: Team) -> tuple[np.ndarray, np.ndarray]:
    """(src, dst) of every one-stage move of ``team``, staying included, sorted by src then dst.

    Sectors the team cannot leave or stand on get only their self-loop.
    """
    return arena.cached(("moves", team), lambda: _moves(arena, team))


def _moves(arena: Arena, team: Team) -> tuple[np.ndarray, np.ndarray]:
    src, dst = arena.arcs
    if team is Team.DEFENDER:
        ok = arena.defender_mask[src] & arena.defender_mask[dst]
    else:
        ok = ~arena.dz_mask[src]
    every = np.arange(arena.n_sectors)
    src = np.concatenate([src[ok], every])
    dst = np.concatenate([dst[ok], every])
    order = np.lexsort((dst, src))
    src, dst = src[order], dst[order]
    src.setflags(write=False)
    dst.setflags(write=False)
    return src, dst


def _kernel(arena: Arena, src: np.ndarray, dst: np.ndarray, p: np.ndarray) -> sp.csr_matrix:
    """CSR straight from pairs already sorted by src (no COO round trip)."""
    n = arena.n_sectors
    indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
    return sp.csr_matrix((p, dst.astype(np.int32), indptr), shape=(n, n))


def distance_kernel(
    arena: Arena, beta: np.ndarray, team: Team, n_dsn: int | None = None
) -> sp.csr_matrix:
    """The kernel of (4.34)-(4.35), (4.41) and (4.46)-(4.47) for a distance field ``beta``.

    From s_i, over its neighbourhood N (itself included, n sectors), move to s_k with
    probability (S - beta(s_k)) / ((n - 1) S), S the sum of beta over N: nearer sectors are
    likelier. Staying is the s_k = s_i term, which is (4.35) and equals 1 minus the rest.

    With ``n_dsn`` (4.41), N is only the n_dsn sectors of the neighbourhood (itself included)
    with the smallest beta, ties broken by Euclidean distance to the DZ centre, then by id. As
    printed, (4.41) adds beta(s_i) to the sum once more, so its rows sum to more than 1 when
    s_i is among the chosen; here S is the sum over the chosen set, which is exactly (4.34) when
    the set is the whole neighbourhood. A sector whose neighbourhood has no finite, non-zero
    beta moves uniformly; one with no move at all stays.
    """
    src, dst = moves(arena, team)
    b = np.asarray(beta, dtype=np.float64)[dst]
    if n_dsn is not None and n_dsn >= arena.neighbourhood + 1:
        n_dsn = None  # the whole neighbourhood: exactly (4.34)
    if n_dsn is not None:
        cr, cc = arena.coords(arena.dz_centre)
        euclid = np.hypot(arena.rows[dst] - cr, arena.cols[dst] - cc)
        order = np.lexsort((dst, euclid, b, src))
        src, dst, b = src[order], dst[order], b[order]
        starts = np.searchsorted(src, src, side="left")
        keep = (np.arange(len(src)) - starts) < n_dsn
        src, dst, b = src[keep], dst[keep], b[keep]
    return _kernel(arena, src, dst, _distance_probabilities(b, *_move_facts(arena, src, dst)))


def _move_facts(arena: Arena, src: np.ndarray,
                dst: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What (4.34)-(4.35) needs of the moves (src, dst, sorted by src) besides beta: src, the
    number of moves from it, whether its row is a self-loop, and whether the move stays."""
    count = np.bincount(src, minlength=arena.n_sectors).astype(np.float64)[src]
    return src, count, _fixed_rows(arena)[src], (src == dst).astype(np.float64)


def _distance_probabilities(b: np.ndarray, src: np.ndarray, count: np.ndarray,
                            fixed: np.ndarray, stay: np.ndarray) -> np.ndarray:
    """(4.34)-(4.35) per move, ``b`` = beta of its destination (``_move_facts`` the rest)."""
    finite = np.isfinite(b)
    b_f = np.where(finite, b, 0.0)
    total = np.bincount(src, weights=b_f)[src]
    all_finite = np.bincount(src, weights=~finite)[src] == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        p = (total - b_f) / ((count - 1.0) * total)
    p = np.where(all_finite & (total > 0), p, 1.0 / count)
    p = np.where(count == 1, 1.0, p)
    return np.where(fixed, stay, p)


def distance_kernels(arena: Arena, beta: np.ndarray,
                     team: Team) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """``distance_kernel(arena, beta, team)`` and its transpose I + B G, both read-only: for a
    field that changes every step (4.48), the probabilities are all that is computed, and
    both matrices are shallow copies of ones cached per arena and team with new values."""
    src, dst = moves(arena, team)
    kernel, transposed, order, *facts = arena.cached(("kernel_layout", team),
                                                     lambda: _layout(arena, src, dst))
    p = _distance_probabilities(np.asarray(beta, dtype=np.float64)[dst], *facts)
    out = copy.copy(kernel), copy.copy(transposed)  # the index arrays are read-only
    out[0].data, out[1].data = readonly(p), readonly(p[order])
    return out


def _layout(arena: Arena, src: np.ndarray, dst: np.ndarray) -> tuple[Any, ...]:
    """A kernel over the moves (src, dst) and its transpose (values left at 0), the order that
    takes the kernel's values to the transpose's (rows by dst, then src), and the moves'
    ``_move_facts``."""
    order = np.lexsort((src, dst))
    zeros = np.zeros(len(src))
    return (_kernel(arena, src, dst, zeros), _kernel(arena, dst[order], src[order], zeros),
            order, *_move_facts(arena, src, dst))


def _fixed_rows(arena: Arena) -> np.ndarray:
    """Sectors whose row is a self-loop: obstacles, and the DZ (closed to defenders; attackers
    there have infiltrated and stay)."""
    return arena.obstacle_mask | arena.dz_mask


def defense_kernel(arena: Arena, n_dsn: int | None = None) -> sp.csr_matrix:
    """How the defenders predict an attacker: (4.34), or (4.41) with ``n_dsn``; beta is the
    distance to the DZ centre. Constant in time: computed once per arena and ``n_dsn``."""
    return arena.cached(
        ("defense_kernel", n_dsn),
        lambda: distance_kernel(arena, arena.dist_to_dz_centre, Team.ATTACKER, n_dsn),
    )


def route_kernel(arena: Arena, wander: float) -> sp.csr_matrix:
    """An attacker walking into the DZ by moves (beyond the thesis): with probability
    ``wander`` to a neighbour as far from the DZ (in moves), else to one closer, each of its
    kind equally likely (staying where there is none). This is the law ``scripted`` draws
    its paths by, as (4.34) is the one ``random-walk`` moves by. Computed once per arena and
    ``wander``."""
    def build() -> sp.csr_matrix:
        src, dst = moves(arena, Team.ATTACKER)
        dist = arena.dist_to_dz
        n = arena.n_sectors
        step = src != dst
        closer = step & (dist[dst] < dist[src])
        level = step & (dist[dst] == dist[src])
        n_closer = np.bincount(src, weights=closer, minlength=n)[src]
        n_level = np.bincount(src, weights=level, minlength=n)[src]
        sideways = np.where(n_level > 0, wander, 0.0)
        onwards = 1.0 - sideways
        with np.errstate(divide="ignore", invalid="ignore"):
            p = (np.where(closer, onwards / n_closer, 0.0)
                 + np.where(level, sideways / n_level, 0.0)
                 + np.where(~step & (n_closer == 0), onwards, 0.0))
        p = np.where(_fixed_rows(arena)[src], (src == dst).astype(np.float64), p)
        return _kernel(arena, src, dst, p)

    return arena.cached(("route_kernel", float(wander)), build)


def uniform_kernel(arena: Arena, team: Team) -> sp.csr_matrix:
    """Every legal move of ``team`` (staying included) equally likely; computed once."""
    def build() -> sp.csr_matrix:
        src, dst = moves(arena, team)
        count = np.bincount(src, minlength=arena.n_sectors).astype(np.float64)
        p = 1.0 / count[src]
        p = np.where(_fixed_rows(arena)[src], (src == dst).astype(np.float64), p)
        return _kernel(arena, src, dst, p)

    return arena.cached(("uniform_kernel", team), build)


def velocity_kernel(arena: Arena, direction: tuple[int, int], team: Team) -> sp.csr_matrix:
    """(4.52)-(4.57): moves scored by their inner product with the last move ``direction``.

    ``direction`` is (d_row, d_col) of the last move, each in {-1, 0, 1}. A move with inner
    product < 0 gets 0, = 0 gets 1/12, > 0 gets 1/4, and staying takes the remainder (4.57).
    A unit that did not move (direction (0, 0), also used on a match's first step) thus moves
    to each neighbour with 1/12 and stays with the rest: 1/3 in open field. Computed once per
    arena, direction and team (nine directions at most).
    """
    direction = (int(np.sign(direction[0])), int(np.sign(direction[1])))

    def build() -> sp.csr_matrix:
        src, dst = moves(arena, team)
        dr = arena.rows[dst] - arena.rows[src]
        dc = arena.cols[dst] - arena.cols[src]
        inner = direction[0] * dr + direction[1] * dc
        p = np.choose(np.sign(inner) + 1, VELOCITY_PROBABILITIES)
        stay = src == dst
        p = np.where(stay, 0.0, p)
        p = np.where(_fixed_rows(arena)[src], 0.0, p)
        moved = np.bincount(src, weights=p, minlength=arena.n_sectors)
        p = np.where(stay, 1.0 - moved[src], p)
        return _kernel(arena, src, dst, p)

    return arena.cached(("velocity_kernel", direction, team), build)


def feedback_matrix(arena: Arena, kernel: sp.csr_matrix) -> sp.csr_matrix:
    """G of (4.37), arc-indexed: G[arc s_i -> s_k, s_i] = P[s_i, s_k] for every real arc.

    With B = B_in - B_out, ``I + B @ G`` equals ``kernel.T`` wherever the kernel only uses
    real arcs (staying is the diagonal, (4.38)).
    """
    src, dst = arena.arcs
    values = np.asarray(kernel[src, dst]).ravel()
    return sp.csr_matrix((values, (np.arange(len(src)), src)),
                         shape=(arena.n_arcs, arena.n_sectors))
