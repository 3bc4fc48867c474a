"""Defender baselines: stay, greedy pursuit, assignment."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tests.conftest import make_arena
from tests.strategies.test_attacker_models import defender_views
from tournament import Observation
from tournament.play.simple import play_match
from tournament.plugins.manager import arena_registry
from tournament.strategies.attacker_models import KNOWN_LP_ATTACKS, AttackerModels
from tournament.strategies.baseline import Assignment, Greedy, Stay
from tournament.strategies.lp import RECOMMENDED_ATTACK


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


def test_adaptive_assignment_intercepts_drones_the_shortest_model_lets_in(thesis, strategies):
    def infiltrations(spec: str) -> int:
        return sum(play_match(thesis, strategies.create(spec), strategies.create("drone"),
                              s).outcome.infiltrations for s in range(8))

    assert infiltrations("assign:model=adaptive") < infiltrations("assign")


def test_assignment_memory_must_be_positive():
    with pytest.raises(ValueError, match="memory must be at least 1"):
        Assignment(memory=0)


def test_assignment_that_knows_the_lp_attacks_takes_the_foretold_sector(strategies):
    walls = arena_registry().get("walls-300")
    views = defender_views(walls, strategies, RECOMMENDED_ATTACK, 0, "assign:known=lp")
    models = AttackerModels(walls, memory=3, known=KNOWN_LP_ATTACKS)
    taken = 0
    for view, after in itertools.pairwise(views):
        models.update(view)
        dist = walls.distances_from(view.own, defenders=True)
        for a in np.flatnonzero(view.enemy_active):
            nxt = models.foretold(int(a))
            if nxt is not None and dist[:, nxt].min() <= 1:
                assert not after.enemy_active[a]  # a defender went there and took it
                taken += 1
    assert taken > 0


def test_known_lp_attacks_cut_infiltrations_of_the_recommended_attack(strategies):
    walls = arena_registry().get("walls-300")
    plain = play_match(walls, strategies.create("assign"), strategies.create(RECOMMENDED_ATTACK), 0)
    known = play_match(walls, strategies.create("assign:known=lp"),
                       strategies.create(RECOMMENDED_ATTACK), 0)
    assert known.outcome.infiltrations < plain.outcome.infiltrations


def _small_last_line():
    """``small``'s seed 1562705276290996064 at step 2: attacker 0 two moves from the
    one-sector DZ at (4, 4), its way in through (4, 3) or (5, 3); the defenders at (4, 2)
    and (4, 3) can cover both, but plain ``assign`` sends one after attacker 1."""
    small = arena_registry().get("small")
    w = small.width
    own, enemy = [4 * w + 2, 4 * w + 3], [5 * w + 2, 5 * w]
    prev = [5 * w + 1, 6 * w]
    view = Observation(2, np.array(own), np.ones(2, bool), np.array(enemy), np.ones(2, bool),
                       np.array(prev), np.array([4 * w + 3, 5 * w + 4]))
    return small, view


def test_cover_puts_defenders_on_the_attackers_ways_in():
    small, view = _small_last_line()
    w = small.width
    plain, covering = Assignment(), Assignment(cover=2)
    for strategy in (plain, covering):
        strategy.start(small, strategy.teams[0], np.random.default_rng(0))
    ways_in = {4 * w + 3, 5 * w + 3}
    assert not ways_in <= set(plain.step(view).tolist())
    assert set(covering.step(view).tolist()) == ways_in


def test_cover_leaves_attackers_far_from_the_dz_alone():
    small, view = _small_last_line()
    covering = Assignment(cover=1)  # attacker 0 is two moves out: not yet the last line
    plain = Assignment()
    for strategy in (plain, covering):
        strategy.start(small, strategy.teams[0], np.random.default_rng(0))
    assert covering.step(view).tolist() == plain.step(view).tolist()


def test_cover_must_not_be_negative():
    with pytest.raises(ValueError, match="cover must be at least 0"):
        Assignment(cover=-1)


def test_cover_cuts_infiltrations_of_scripted_paths_on_small(strategies):
    small = arena_registry().get("small")

    def infiltrations(spec: str) -> int:
        return sum(play_match(small, strategies.create(spec), strategies.create("scripted"),
                              s).outcome.infiltrations for s in range(60))

    assert infiltrations("assign:cover=2") < infiltrations("assign")
