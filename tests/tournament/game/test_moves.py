"""Strategy-writer helpers: stepping towards targets, resolving clashes."""

from __future__ import annotations

import numpy as np

from tests.conftest import make_arena
from tournament.game.moves import candidates, resolve_clashes, step_towards


def test_resolve_clashes_lowest_unit_wins_and_loser_stays():
    out = resolve_clashes(np.array([1, 3]), np.array([2, 2]))
    assert out.tolist() == [2, 3]


def test_resolve_clashes_a_staying_unit_keeps_its_sector():
    out = resolve_clashes(np.array([1, 2]), np.array([2, 2]))
    assert out.tolist() == [1, 2]


def test_resolve_clashes_cascades():
    # 0 wants 1's sector, 1 wants 2's, 2 stays: 1 is bumped, so 0 is bumped too.
    out = resolve_clashes(np.array([10, 11, 12]), np.array([11, 12, 12]))
    assert out.tolist() == [10, 11, 12]


def test_resolve_clashes_ignores_inactive_units():
    out = resolve_clashes(np.array([1, 2]), np.array([2, 5]), np.array([True, False]))
    assert out.tolist() == [2, 2]


def test_resolve_clashes_random_orders_never_clash():
    rng = np.random.default_rng(0)
    for _ in range(200):
        current = rng.choice(30, size=6, replace=False)
        desired = rng.integers(0, 30, size=6)
        out = resolve_clashes(current, desired)
        assert len(set(out.tolist())) == 6
        assert ((out == desired) | (out == current)).all()


def test_resolve_clashes_ends_when_units_already_share_a_sector():
    # Sensed positions (the Cornell engine's) can put two robots in one sector.
    out = resolve_clashes(np.array([4, 4, 7]), np.array([4, 4, 4]))
    assert out.tolist() == [4, 4, 7]
    out = resolve_clashes(np.array([4, 4]), np.array([5, 5]))
    assert out.tolist() == [5, 4]


def test_step_towards_goes_around_the_dz_for_defenders():
    arena = make_arena()
    here, goal = 3 * 7 + 2, 3 * 7 + 4
    nxt = step_towards(arena, np.array([here]), np.array([goal]), defender=True)[0]
    assert nxt in (2 * 7 + 3, 4 * 7 + 3)
    nxt = step_towards(arena, np.array([here]), np.array([goal]), defender=False)[0]
    assert nxt == 3 * 7 + 3


def test_candidates_start_with_staying():
    arena = make_arena()
    cand = candidates(arena, 3 * 7 + 2, defender=True)
    assert cand[0] == 3 * 7 + 2 and 3 * 7 + 3 not in cand and len(cand) == 8
