"""Predictor speed (targets: g-alt, 3 units, N_p = 6 on thesis-300 < 0.3 ms per call;
30 units, N_p = 20 on a 100 x 100 arena < 20 ms). The G of an arena is built once, outside
the timed call."""

from __future__ import annotations

import numpy as np
import pytest

from tournament.game.arena_file import arena_from_dict
from tournament.game.team import Team
from tournament.planning.predictor import Situation
from tournament.plugins.manager import arena_registry, predictor_registry


@pytest.fixture(scope="module")
def thesis():
    return arena_registry().get("thesis-300")


@pytest.fixture(scope="module")
def big():
    return arena_from_dict({
        "width": 100, "height": 100, "max_steps": 200,
        "defense_zone": {"sectors": [{"rows": [48, 51], "cols": [48, 51]}]},
        "defenders": {"count": 3, "start": [[45, 45], [55, 55], [45, 55]]},
        "attackers": {"count": 30, "spawn": [{"border": 10}]},
    }, source="benchmark", default_name="grid-100")


@pytest.mark.parametrize("spec", ["g-alt:n_dsn=6", "g-defense", "g-velocity", "g-combined",
                                  "uniform"])
def test_thesis_3_units_6_stages(benchmark, thesis, spec):
    predictor = predictor_registry().create(spec)
    situation = Situation(np.array([0, 19, 299]), enemy_prev=np.array([1, 18, 298]))
    predictor.predict(thesis, situation, 6)  # builds and caches the arena's G
    out = benchmark(predictor.predict, thesis, situation, 6)
    assert out.shape == (6, 3, 300)


def test_thesis_g_attack(benchmark, thesis):
    predictor = predictor_registry().create("g-attack")
    situation = Situation(np.array(thesis.defenders.start), Team.DEFENDER,
                          own=np.array([0, 19, 299]))
    out = benchmark(predictor.predict, thesis, situation, 6)
    assert out.shape == (6, 3, 300)


def test_thesis_g_attack_every_operator_built(benchmark, thesis):
    """g-attack with none of its six per-stage operators (4.46)-(4.48) cached: the attackers
    at new sectors every round and the operator cache emptied, as on a cache miss in play."""
    from tournament.strategies.predictors import _ATTACK_OPERATORS

    predictor = predictor_registry().create("g-attack")
    free = np.flatnonzero(thesis.free_mask & ~thesis.dz_mask)
    rng = np.random.default_rng(0)
    defenders = np.array(thesis.defenders.start)

    def setup():
        _ATTACK_OPERATORS.clear()
        own = rng.choice(free, 3, replace=False)
        return (thesis, Situation(defenders, Team.DEFENDER, own=own), 6), {}

    out = benchmark.pedantic(predictor.predict, setup=setup, rounds=300)
    assert out.shape == (6, 3, 300)
    assert np.allclose(out.sum(axis=2), 1.0)


@pytest.mark.parametrize("spec", ["g-alt:n_dsn=6", "g-defense"])
def test_grid_100_30_units_20_stages(benchmark, big, spec):
    predictor = predictor_registry().create(spec)
    units = big.attackers.sample(np.random.default_rng(0))
    situation = Situation(units)
    predictor.predict(big, situation, 20)
    out = benchmark(predictor.predict, big, situation, 20)
    assert out.shape == (20, 30, 10_000)
