"""Unweighted shortest paths: the same as scipy.sparse.csgraph's, on either side of the size
where the search hands over to it."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse import csgraph

from tournament.game import graphs


@pytest.mark.parametrize("limit", [graphs.SPARSE_BFS_NODES, 0])  # searched here, by csgraph
def test_hops_are_csgraphs_shortest_paths(monkeypatch, limit):
    monkeypatch.setattr(graphs, "SPARSE_BFS_NODES", limit)
    rng = np.random.default_rng(0)
    for _ in range(60):
        n = int(rng.integers(1, 40))
        arcs = rng.random((n, n)) < rng.choice([0.0, 0.03, 0.1, 0.4])
        graph = sp.csr_matrix(arcs.astype(np.int8))
        sources = None if rng.random() < 0.5 else rng.integers(0, n, int(rng.integers(1, 4)))
        expected = csgraph.shortest_path(graph, unweighted=True, directed=True,
                                         indices=sources)
        got = graphs.hops(graph, sources)
        assert got.dtype == np.float64 and np.array_equal(got, np.atleast_2d(expected))
