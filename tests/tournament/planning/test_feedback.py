"""Transition kernels of section 4.5, checked against values computed by hand from the formulas."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tests.conftest import make_arena
from tournament.game.team import Team
from tournament.planning.feedback import (
    defense_kernel,
    distance_kernel,
    distance_kernels,
    feedback_matrix,
    route_kernel,
    uniform_kernel,
    velocity_kernel,
)

# The 7 x 7 test arena: DZ centre (3, 3) = sector 24, so beta(r, c) = max(|r - 3|, |c - 3|).


def sid(r: int, c: int) -> int:
    return 7 * r + c


def beta(r: int, c: int) -> int:
    return max(abs(r - 3), abs(c - 3))


def neighbourhood(r: int, c: int) -> list[tuple[int, int]]:
    return [(r + dr, c + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)
            if 0 <= r + dr < 7 and 0 <= c + dc < 7]


def test_4_34_and_4_35_interior_sector():
    p = defense_kernel(make_arena()).toarray()
    r, c = 1, 2
    hood = neighbourhood(r, c)
    s = sum(beta(*x) for x in hood)  # the bracket of (4.34): beta(s_i) + sum over neighbours
    n = len(hood)
    for k in hood:
        if k != (r, c):
            assert p[sid(r, c), sid(*k)] == pytest.approx((s - beta(*k)) / ((n - 1) * s))
    # (4.35): staying is the sum over the neighbours only, over the same denominator.
    stay = sum(beta(*x) for x in hood if x != (r, c)) / ((n - 1) * s)
    assert p[sid(r, c), sid(r, c)] == pytest.approx(stay)
    assert p[sid(r, c)].sum() == pytest.approx(1.0)


def test_4_34_corner_sector():
    p = defense_kernel(make_arena()).toarray()
    s, n = 3 + 3 + 3 + 2, 4  # (0,0), (0,1), (1,0): beta 3; (1,1): beta 2
    assert p[0, 0] == pytest.approx((s - 3) / ((n - 1) * s))
    assert p[0, sid(1, 1)] == pytest.approx((s - 2) / ((n - 1) * s))


def test_4_41_with_the_normalisation_fix():
    p = defense_kernel(make_arena(), n_dsn=6).toarray()
    r, c = 1, 2
    hood = sorted(neighbourhood(r, c), key=lambda x: (beta(*x), np.hypot(x[0] - 3, x[1] - 3),
                                                      sid(*x)))
    chosen = hood[:6]
    s = sum(beta(*x) for x in chosen)  # S over the chosen set (docs/thesis.md)
    for k in chosen:
        assert p[sid(r, c), sid(*k)] == pytest.approx((s - beta(*k)) / (5 * s))
    assert np.count_nonzero(p[sid(r, c)]) == 6
    assert p[sid(r, c)].sum() == pytest.approx(1.0)


def test_4_41_equals_4_34_on_the_whole_neighbourhood():
    arena = make_arena(obstacles=[[0, 5], [5, 5]])
    assert np.array_equal(defense_kernel(arena, n_dsn=9).toarray(),
                          defense_kernel(arena).toarray())


@pytest.mark.parametrize(("direction", "expected"), [
    ((0, 1), {(-1, 1): 1 / 4, (0, 1): 1 / 4, (1, 1): 1 / 4, (-1, 0): 1 / 12, (1, 0): 1 / 12,
              (0, 0): 1 / 12}),
    ((1, 1), {(1, 1): 1 / 4, (1, 0): 1 / 4, (0, 1): 1 / 4, (1, -1): 1 / 12, (-1, 1): 1 / 12,
              (0, 0): 1 / 12}),
    ((0, 0), {**{(dr, dc): 1 / 12 for dr in (-1, 0, 1) for dc in (-1, 0, 1)
                 if (dr, dc) != (0, 0)}, (0, 0): 1 / 3}),
])
def test_4_54_velocity_probabilities(direction, expected):
    p = velocity_kernel(make_arena(), direction, Team.ATTACKER).toarray()
    here = sid(5, 2)
    row = {(divmod(k, 7)[0] - 5, divmod(k, 7)[1] - 2): v for k, v in enumerate(p[here]) if v}
    assert row == pytest.approx(expected)


def test_velocity_blocked_moves_go_to_staying():
    p = velocity_kernel(make_arena(), (0, 1), Team.ATTACKER).toarray()
    here = sid(2, 6)  # on the east edge: the three forward moves are off the grid
    assert p[here, here] == pytest.approx(1 - 2 / 12)


def test_defenders_never_move_into_the_dz():
    arena = make_arena()
    for kernel in (uniform_kernel(arena, Team.DEFENDER),
                   velocity_kernel(arena, (1, 1), Team.DEFENDER),
                   distance_kernel(arena, arena.dist_to_dz_centre, Team.DEFENDER)):
        dense = kernel.toarray()
        off_dz = ~arena.dz_mask
        assert dense[np.ix_(off_dz, arena.dz_mask)].sum() == 0


def test_rows_are_distributions_on_every_shipped_arena(arenas):
    for name in arenas.names():
        arena = arenas.get(name)
        kernels = [defense_kernel(arena), defense_kernel(arena, 6)]
        kernels += [route_kernel(arena, w) for w in (0.0, 0.3, 1.0)]
        for team in Team:
            kernels += [uniform_kernel(arena, team)]
            kernels += [velocity_kernel(arena, (dr, dc), team)
                        for dr in (-1, 0, 1) for dc in (-1, 0, 1)]
        for kernel in kernels:
            assert kernel.data.min() >= 0
            # Every row, borders, obstacles and the DZ included, sums to 1 ...
            assert np.allclose(np.asarray(kernel.sum(axis=1)).ravel(), 1.0)
            # ... and nothing flows from a free sector onto an obstacle.
            dense = kernel.toarray()
            assert dense[np.ix_(arena.free_mask, arena.obstacle_mask)].sum() == 0


def test_identity_plus_b_g_is_the_kernel_transposed(arenas):
    for name in arenas.names():
        arena = arenas.get(name)
        b = (arena.b_in - arena.b_out).toarray()
        for kernel in (defense_kernel(arena, 6), velocity_kernel(arena, (0, 1), Team.ATTACKER),
                       uniform_kernel(arena, Team.DEFENDER)):
            g = feedback_matrix(arena, kernel).toarray()
            assert np.allclose(np.eye(arena.n_sectors) + b @ g, kernel.toarray().T)


def test_distance_kernels_are_the_kernel_and_its_transpose_exactly(arenas):
    """The per-step kernels of (4.46)-(4.48) over cached index arrays: the same values as
    ``distance_kernel`` and scipy's transpose, bit for bit, and read-only."""
    rng = np.random.default_rng(0)
    for name in arenas.names():
        arena = arenas.get(name)
        free = np.flatnonzero(arena.free_mask & ~arena.dz_mask)
        for team in Team:
            for _ in range(5):
                targets = rng.choice(free, min(3, len(free)), replace=False)
                beta = arena.distances_from(targets,
                                            defenders=team is Team.DEFENDER).min(axis=0)
                kernel, transposed = distance_kernels(arena, beta, team)
                expected = distance_kernel(arena, beta, team)
                for got, want in ((kernel, expected), (transposed, expected.T.tocsr())):
                    want.sort_indices()
                    assert np.array_equal(got.indptr, want.indptr)
                    assert np.array_equal(got.indices, want.indices)
                    assert np.array_equal(got.data, want.data)
                    for array in (got.data, got.indices, got.indptr):
                        with pytest.raises(ValueError):
                            array.setflags(write=True)


def test_route_kernel_by_hand():
    # (0, 1) in the 7 x 7 arena, DZ (3, 3): closer (1, 1), (1, 2); as far (0, 0), (0, 2), (1, 0)
    arena = make_arena()
    row = route_kernel(arena, 0.3).toarray()[sid(0, 1)]
    expected = {sid(1, 1): 0.35, sid(1, 2): 0.35, sid(0, 0): 0.1, sid(0, 2): 0.1,
                sid(1, 0): 0.1}
    assert {int(s): round(float(row[s]), 12) for s in np.flatnonzero(row)} == expected
    straight = route_kernel(arena, 0.0).toarray()[sid(0, 1)]
    assert {int(s): float(straight[s]) for s in np.flatnonzero(straight)} == {
        sid(1, 1): 0.5, sid(1, 2): 0.5}


def test_scripted_paths_take_only_moves_the_route_kernel_allows(thesis, strategies):
    kernel = route_kernel(thesis, 0.3).toarray()
    for seed in range(5):
        scripted = strategies.create("scripted")
        scripted.start(thesis, Team.ATTACKER, np.random.default_rng(seed))
        path = scripted.generate(int(np.flatnonzero(~thesis.dz_mask & thesis.free_mask)[seed]))
        assert all(kernel[a, b] > 0 for a, b in itertools.pairwise(path))
