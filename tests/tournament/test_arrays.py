"""unique_ints is np.unique for integer arrays."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from tournament.arrays import unique_ints


@given(st.lists(st.integers(-2**62, 2**62), max_size=200))
def test_unique_ints_is_np_unique(values):
    array = np.array(values, dtype=np.int64)
    assert np.array_equal(unique_ints(array), np.unique(array))


def test_unique_ints_of_a_table_flattens_it():
    assert unique_ints(np.array([[3, 1], [1, 2]])).tolist() == [1, 2, 3]
