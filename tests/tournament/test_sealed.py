"""Sealed values: read-only for good, views of one's own, built once."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from tournament.sealed import readonly, seal, shared, view


def test_a_sealed_array_cannot_be_made_writable():
    a = readonly(np.arange(6).reshape(2, 3))
    for array in (a, a.view(), a[:, 1], view(a)):
        with pytest.raises(ValueError):
            array.setflags(write=True)
        with pytest.raises(ValueError):
            array[...] = 0
    assert a.tolist() == [[0, 1, 2], [3, 4, 5]]


def test_views_are_objects_of_their_own():
    a = seal(np.arange(6))
    mine = view(a)
    mine.shape = (2, 3)
    assert a.shape == (6,) and np.shares_memory(a, mine)


def test_sealed_sparse_matrices_work_and_stay_unwritable():
    m = seal(sp.random(30, 30, density=0.2, format="csr", random_state=1))
    mine = view(m)
    mine.data = np.zeros_like(mine.data)  # replaces the holder's own wrapper only
    assert m.data.any() and not m.data.flags.writeable
    with pytest.raises(ValueError):
        view(m).data[0] = 1
    ones = np.ones(30)
    assert np.allclose(view(m) @ ones, m.toarray() @ ones)
    assert np.allclose((view(m).T @ ones), m.toarray().T @ ones)


def test_tuples_are_sealed_throughout_and_shared_builds_once():
    calls = []
    key = ("test-sealed", object())
    first = shared(key, lambda: calls.append(1) or (np.arange(3), np.ones(2)))
    again = shared(key, lambda: calls.append(1) or None)
    assert first is again and calls == [1]
    assert not any(part.flags.writeable for part in first)
