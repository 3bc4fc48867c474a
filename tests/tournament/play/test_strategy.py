"""What a strategy is shown: observations, copies of the team's own over sealed buffers."""

from __future__ import annotations

import numpy as np
import pytest

from tournament.play.strategy import observe, observe_both


def test_both_teams_observations_are_each_teams_own_observe():
    d, a = np.array([3, 4, 5]), np.array([10, 11])
    d_on, a_on = np.ones(3, bool), np.array([True, False])
    d_prev, a_prev = np.array([2, 4, 6]), np.array([9, 11])
    defender, attacker = observe_both(7, d, d_on, a, a_on, d_prev, a_prev)
    expected = (observe(7, d, d_on, a, a_on, a_prev, d_prev),
                observe(7, a, a_on, d, d_on, d_prev, a_prev))
    for seen, want in zip((defender, attacker), expected, strict=True):
        assert seen.step == want.step == 7
        for name in ("own", "own_active", "enemy", "enemy_active", "enemy_prev", "own_prev"):
            got, ref = getattr(seen, name), getattr(want, name)
            assert got.dtype == ref.dtype and got.tolist() == ref.tolist()
    assert defender.own.base is not attacker.enemy.base  # a buffer of its own each


def test_an_observation_cannot_be_written_or_made_writable():
    defender, _ = observe_both(0, np.array([1]), np.ones(1, bool), np.array([2]),
                               np.ones(1, bool), np.array([1]), np.array([2]))
    for array in (defender.own, defender.own_active, defender.enemy_prev):
        with pytest.raises(ValueError):
            array[0] = 0
        with pytest.raises(ValueError):
            array.setflags(write=True)
    with pytest.raises(AttributeError):
        defender.own = np.array([5])  # type: ignore[misc]
