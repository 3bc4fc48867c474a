"""Transition kernels of the enemy feedback laws (thesis section 4.5), shared by planners."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from tournament.arena import Arena


def defense_kernel(arena: Arena, n_dsn: int | None = None) -> sp.csr_matrix:
    """P[s_i, s_k]: probability that an attacker at s_i moves to s_k (s_k = s_i: it stays).

    (4.34)-(4.35) with ``n_dsn`` None: every neighbour of s_i, itself included, with
    probability (S - beta(s_k)) / ((n - 1) S), where beta is the distance to the DZ centre,
    n the number of sectors in the neighbourhood and S the sum of their beta.

    (4.41) with ``n_dsn`` given: the same over only the n_dsn sectors of the neighbourhood
    (itself included) closest to the DZ centre. As printed, (4.41) adds beta(s_i) to the sum
    once more, so its rows sum to more than 1 when s_i is among the chosen; here S is the sum of
    beta over the chosen set, which is exactly (4.34) when the set is the whole neighbourhood.
    Ties in beta are broken by Euclidean distance to the DZ centre, then by sector id.

    A sector that cannot reach the DZ centre moves uniformly; an isolated one stays. Obstacle
    rows are all zero. Computed once per arena and ``n_dsn``.
    """
    return arena.cached(("defense_kernel", n_dsn), lambda: _defense_kernel(arena, n_dsn))


def _defense_kernel(arena: Arena, n_dsn: int | None) -> sp.csr_matrix:
    src, dst = arena.arcs
    free = np.flatnonzero(arena.free_mask)
    src = np.concatenate([src, free])
    dst = np.concatenate([dst, free])
    beta = arena.dist_to_dz_centre[dst]
    cr, cc = arena.coords(arena.dz_centre)
    euclid = np.hypot(arena.rows[dst] - cr, arena.cols[dst] - cc)
    order = np.lexsort((dst, euclid, beta, src))
    src, dst, beta = src[order], dst[order], beta[order]
    n = arena.n_sectors
    if n_dsn is not None:
        starts = np.searchsorted(src, src, side="left")
        keep = (np.arange(len(src)) - starts) < n_dsn
        src, dst, beta = src[keep], dst[keep], beta[keep]
    reachable = np.isfinite(arena.dist_to_dz_centre)[src]
    beta_f = np.where(reachable, beta, 0.0)
    total = np.bincount(src, weights=beta_f, minlength=n)
    count = np.bincount(src, minlength=n).astype(np.float64)
    s_tot, n_tot = total[src], count[src]
    with np.errstate(divide="ignore", invalid="ignore"):
        p = (s_tot - beta_f) / ((n_tot - 1.0) * s_tot)
    uniform = ~reachable | (s_tot == 0)
    p = np.where(uniform, 1.0 / n_tot, p)
    p = np.where(n_tot == 1, 1.0, p)
    return sp.csr_matrix((p, (src, dst)), shape=(n, n))
