"""The defense transition kernel of (4.34)/(4.41), checked against hand computation."""

from __future__ import annotations

import numpy as np

from tests.conftest import make_arena
from tournament.feedback import defense_kernel


def test_corner_sector_matches_4_34_by_hand():
    arena = make_arena()  # 7 x 7, DZ centre (3, 3)
    p = defense_kernel(arena).toarray()
    # Sector (0, 0): itself beta 3, (0, 1) 3, (1, 0) 3, (1, 1) 2. S = 11, n = 4.
    s, n = 3 + 3 + 3 + 2, 4
    assert np.isclose(p[0, 0], (s - 3) / ((n - 1) * s))  # (4.35): stay
    assert np.isclose(p[0, 1], (s - 3) / ((n - 1) * s))
    assert np.isclose(p[0, 8], (s - 2) / ((n - 1) * s))
    assert np.isclose(p[0].sum(), 1.0)


def test_n_dsn_keeps_the_closest_sectors_and_normalises():
    arena = make_arena()
    p = defense_kernel(arena, n_dsn=2).toarray()
    # From (0, 0) the two closest are (1, 1) (beta 2) and then, of the three at beta 3, the
    # one nearest the centre in Euclidean terms: (0, 1) and (1, 0) tie at sqrt(13), (0, 0) is
    # sqrt(18); the lower id, (0, 1), is kept. S = 2 + 3 = 5, n = 2.
    assert np.isclose(p[0, 8], (5 - 2) / 5) and np.isclose(p[0, 1], (5 - 3) / 5)
    assert np.count_nonzero(p[0]) == 2


def test_rows_are_distributions_on_every_shipped_arena(arenas):
    for name in arenas.names():
        arena = arenas.get(name)
        for n_dsn in (None, 6):
            p = defense_kernel(arena, n_dsn)
            sums = np.asarray(p.sum(axis=1)).ravel()
            assert np.allclose(sums[arena.free_mask], 1.0)
            assert (sums[arena.obstacle_mask] == 0).all()
            assert p.data.min() >= 0
