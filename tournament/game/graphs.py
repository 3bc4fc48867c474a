"""Unweighted shortest paths on a sparse directed graph, as
``scipy.sparse.csgraph.shortest_path(graph, unweighted=True, directed=True)`` gives them
(float64 moves, ``inf`` where unreachable). On graphs of up to ``SPARSE_BFS_NODES`` nodes
they come from a breadth-first search from all sources at once on scipy.sparse products,
which does not load ``scipy.sparse.csgraph`` (and with it scipy.linalg: a third of
``tournament play``'s start); on larger ones, whose searches run deeper, from csgraph itself
(per search level the products cost a fixed overhead that csgraph does not pay)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

SPARSE_BFS_NODES = 1024
"""Nodes up to which the search runs here: all pairs of 1,024 sectors of a grid in 0.36 s,
csgraph 0.23 s once loaded (0.15 s more)."""


def hops(graph: sp.csr_matrix, sources: Sequence[int] | np.ndarray | None = None
         ) -> np.ndarray:
    """Moves from each of ``sources`` (default: every node) to every node along the arcs of
    ``graph`` (its stored entries): shape (sources, nodes)."""
    n = graph.shape[0]
    rows = np.arange(n) if sources is None else np.asarray(sources, dtype=np.int64).ravel()
    if n > SPARSE_BFS_NODES:
        from scipy.sparse import csgraph

        indices = None if sources is None else rows
        return np.atleast_2d(csgraph.shortest_path(graph, unweighted=True, directed=True,
                                                   indices=indices))
    arcs = sp.csr_matrix((np.ones(len(graph.indices), dtype=np.int32), graph.indices,
                          graph.indptr), shape=graph.shape)
    k = len(rows)
    dist = np.full((k, n), np.inf)
    dist[np.arange(k), rows] = 0.0
    frontier = sp.csr_matrix((np.ones(k, dtype=np.int32), (np.arange(k), rows)), shape=(k, n))
    level = 0
    while frontier.nnz:
        level += 1
        reached = (frontier @ arcs).tocoo()
        new = np.isinf(dist[reached.row, reached.col])
        source, node = reached.row[new], reached.col[new]
        dist[source, node] = level
        frontier = sp.csr_matrix((np.ones(len(source), dtype=np.int32), (source, node)),
                                 shape=(k, n))
    return dist
