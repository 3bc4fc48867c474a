"""Defender baselines: stay, greedy pursuit, assignment."""

from __future__ import annotations

import numpy as np

from tests.conftest import make_arena
from tournament import Observation
from tournament.engine import play_match
from tournament.strategies.baseline import Assignment, Greedy, Stay


def obs_for(own, enemy, step=0):
    own, enemy = np.array(own), np.array(enemy)
    return Observation(step, own, np.ones(len(own), bool), enemy, np.ones(len(enemy), bool),
                       enemy, own)


def test_stay_stays(thesis, strategies):
    record = play_match(thesis, Stay(), strategies.create("drone"), 0)
    assert all(row == record.defender_positions[0] for row in record.defender_positions)


def test_greedy_steps_towards_the_nearest_attacker():
    arena = make_arena(width=9, height=9, defense_zone={"sectors": [[8, 8]]},
                       defenders={"count": 1, "start": [[4, 4]]},
                       attackers={"count": 2, "start": [[4, 7], [0, 0]]})
    greedy = Greedy()
    greedy.start(arena, greedy.teams[0], np.random.default_rng(0))
    nxt = greedy.step(obs_for([4 * 9 + 4], [4 * 9 + 7, 0]))
    assert nxt.tolist() == [4 * 9 + 5]


def test_assignment_sends_one_defender_per_attacker():
    arena = make_arena(width=11, height=11, defense_zone={"sectors": [[5, 5]]},
                       defenders={"count": 2, "start": [[4, 5], [6, 5]]},
                       attackers={"count": 2, "start": [[0, 5], [10, 5]]})
    assign = Assignment()
    assign.start(arena, assign.teams[0], np.random.default_rng(0))
    nxt = assign.step(obs_for([4 * 11 + 5, 6 * 11 + 5], [5, 10 * 11 + 5]))
    # The northern defender goes north and the southern one south, not both the same way.
    rows = nxt // 11
    assert rows[0] < 4 and rows[1] > 6


def test_assignment_intercept_points_lie_on_the_predicted_path(thesis):
    assign = Assignment()
    assign.start(thesis, assign.teams[0], np.random.default_rng(0))
    path = assign.predicted_path(0)
    assert thesis.dz_mask[path[-1]] and len(path) == thesis.dist_to_dz[0] + 1


def test_baselines_beat_staying_home(thesis, strategies):
    def infiltrations(defender: str) -> float:
        return np.mean([play_match(thesis, strategies.create(defender),
                                   strategies.create("scripted"), s).outcome.infiltrations
                        for s in range(15)])

    stay, greedy, assign = infiltrations("stay"), infiltrations("greedy"), infiltrations("assign")
    assert assign < greedy < stay
