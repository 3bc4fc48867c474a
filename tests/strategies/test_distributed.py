"""dlp's distributed defense: each defender plans alone, and together they play by the rules."""

from __future__ import annotations

import numpy as np
import pytest

from tournament import Observation, Team
from tournament.errors import SpecError
from tournament.play.simple import play_match


def test_the_dlp_scenario_is_shipped(arenas):
    arena = arenas.get("dlp-9v4")
    assert (arena.width, arena.height, arena.defenders.count, arena.attackers.count) == (
        10, 10, 9, 4)
    assert arena.defense_zone == (34,) and sorted(arena.low_energy_zone) == [24, 33, 35, 44]
    assert sorted(arena.obstacles) == sorted(s - 1 for s in (33, 24, 26, 47, 56, 44, 46))
    assert arena.rules.capture == "adjacent" and arena.max_steps == 96


@pytest.mark.parametrize("spec", ["dlp-defense", "dlp-defense:sense=local",
                                  "dlp-defense:radius=0", "dlp-defense:backend=flow"])
@pytest.mark.parametrize("arena_name", ["dlp-9v4", "thesis-300"])
def test_it_plays_full_matches(arenas, strategies, spec, arena_name):
    record = play_match(arenas.get(arena_name), strategies.create(spec),
                        strategies.create("lp-attack"), 1)
    assert record.status == "normal", record.message
    planned = [f for f in record.figures["defender"] if f.get("status") == "optimal"]
    assert planned and all(f["time_per_defender_s"] > 0 for f in planned)


def test_one_defender_alone_is_the_centralised_planner(thesis, strategies):
    """With every defender beyond the sensing radius, each plans the LP of one unit: the
    same as the centralised per-unit planner aiming at every attacker."""
    own = np.array([thesis.sector(0, 0), thesis.sector(14, 19), thesis.sector(0, 19)])
    enemy = np.array([thesis.sector(5, 5), thesis.sector(10, 12)])
    obs = Observation(2, own, np.ones(3, bool), enemy, np.ones(2, bool), enemy, own)
    alone = strategies.create("dlp-defense:radius=0,w_lz=0,w_a=1,horizon=6")
    alone.start(thesis, Team.DEFENDER, np.random.default_rng(0))
    moves = np.asarray(alone.step(obs).destinations)
    for i in range(3):
        single = strategies.create("lp-defense")
        single.start(thesis, Team.DEFENDER, np.random.default_rng(0))
        one = Observation(2, own[i : i + 1], np.ones(1, bool), enemy, np.ones(2, bool), enemy,
                          own[i : i + 1])
        assert moves[i] == np.asarray(single.step(one).destinations)[0]


def test_sensing_decides_which_attackers_a_defender_plans_for(thesis, strategies):
    own = np.array([thesis.sector(0, 0), thesis.sector(14, 0), thesis.sector(14, 19)])
    enemy = np.array([thesis.sector(1, 2)])  # only defender 0 senses it within 2
    obs = Observation(2, own, np.ones(3, bool), enemy, np.ones(1, bool), enemy, own)
    local = strategies.create("dlp-defense:sense=local,w_lz=0")
    local.start(thesis, Team.DEFENDER, np.random.default_rng(0))
    moves = np.asarray(local.step(obs).destinations)
    assert moves[0] != own[0]  # it goes for the attacker
    assert (moves[1:] == own[1:]).all()  # the others sense nothing worth a move


def test_no_two_defenders_take_one_sector(thesis, strategies):
    own = np.array([thesis.sector(6, 7), thesis.sector(6, 9), thesis.sector(8, 8)])
    enemy = np.array([thesis.sector(6, 8)])
    obs = Observation(2, own, np.ones(3, bool), enemy, np.ones(1, bool), enemy, own)
    strategy = strategies.create("dlp-defense:radius=0,w_lz=0")
    strategy.start(thesis, Team.DEFENDER, np.random.default_rng(0))
    moves = np.asarray(strategy.step(obs).destinations)
    assert len(set(moves.tolist())) == 3 and moves[0] == enemy[0]  # the first one wins it


def test_parameter_errors(strategies):
    for spec, message in [("dlp-defense:radius=-1", "radius must be at least 0"),
                          ("dlp-defense:sense=near", "must be one of"),
                          ("dlp-defense:w_a=-1", "weights must be non-negative"),
                          ("dlp-defense:predictor=g-attack", "cannot predict attackers")]:
        with pytest.raises(SpecError, match=message):
            strategies.create(spec)
