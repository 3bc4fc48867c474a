"""Propagation of predicted occupancy: sparse products against a dense reference."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import make_arena
from tournament.game.team import Team
from tournament.planning import predictor as predictor_module
from tournament.planning.feedback import defense_kernel, feedback_matrix, velocity_kernel
from tournament.planning.predictor import Operator, PredictionError, Situation, propagate


def dense_reference(arena, kernel, start, horizon):
    """(I + B G)^t x[0] with dense matrices and matrix powers (tests only)."""
    b = (arena.b_in - arena.b_out).toarray()
    m = np.eye(arena.n_sectors) + b @ feedback_matrix(arena, kernel).toarray()
    x0 = np.zeros(arena.n_sectors)
    x0[start] = 1.0
    return np.array([np.linalg.matrix_power(m, t) @ x0 for t in range(1, horizon + 1)])


@pytest.mark.parametrize("force_sparse,cached",
                         [(False, False), (True, False), (False, True), (True, True)])
def test_propagation_matches_the_dense_reference(force_sparse, cached, monkeypatch):
    if force_sparse:
        monkeypatch.setattr(predictor_module, "DENSE_LIMIT", 0)
    arena = make_arena(width=9, height=8, obstacles=[[2, 2], [2, 3], [5, 6]],
                       defense_zone={"sectors": [[4, 4]]},
                       defenders={"count": 1, "start": [[3, 4]]},
                       attackers={"count": 1, "start": [[0, 0]]})
    kernels = [defense_kernel(arena, 6), velocity_kernel(arena, (1, 0), Team.ATTACKER)]
    ops = [Operator(k, ("test", j) if cached else None) for j, k in enumerate(kernels)]
    start = np.array([0, 8 * 9 - 1])
    horizon = 7
    schedule = [[ops[0], ops[1]] for _ in range(horizon)]
    out = propagate(arena, schedule, start)
    for j, kernel in enumerate(kernels):
        assert np.allclose(out[:, j, :], dense_reference(arena, kernel, start[j], horizon))
    total = propagate(arena, schedule, start, total=True)
    assert total.shape == (horizon, arena.n_sectors)
    assert np.allclose(total, out.sum(axis=1), rtol=0, atol=1e-14)


@pytest.mark.parametrize("force_sparse", [False, True])
def test_every_builtin_predictors_total_is_the_sum_of_its_units(force_sparse, monkeypatch,
                                                                thesis):
    from tournament.plugins.manager import predictor_registry

    if force_sparse:
        monkeypatch.setattr(predictor_module, "DENSE_LIMIT", 0)
    registry = predictor_registry()
    enemy = np.array([thesis.sector(0, 0), thesis.sector(14, 19), thesis.sector(7, 2)])
    own = np.array([thesis.sector(6, 9), thesis.sector(8, 10)])
    for name in ("g-defense", "g-alt", "g-velocity", "g-combined", "uniform"):
        p = registry.create(name)
        situation = Situation(enemy, Team.ATTACKER, enemy_prev=enemy - 1, own=own)
        assert np.allclose(p.predict_total(thesis, situation, 6),
                           p.predict(thesis, situation, 6).sum(axis=1), rtol=0, atol=1e-14)
    attack = registry.create("g-attack")
    situation = Situation(own, Team.DEFENDER, own=enemy)
    assert np.allclose(attack.predict_total(thesis, situation, 5),
                       attack.predict(thesis, situation, 5).sum(axis=1), rtol=0, atol=1e-14)


def test_cached_pushes_are_the_stage_by_stage_pushes_and_stay_bounded(monkeypatch):
    monkeypatch.setattr(predictor_module, "_KEPT", predictor_module._PushCache())
    arena = make_arena(width=9, height=8)
    op = Operator(defense_kernel(arena, 6), ("test", "pushes"))
    fresh = Operator(defense_kernel(arena, 6))  # no key: propagated, never cached
    start = np.array([3, 40, 3])
    short = op.pushes(start, 3)
    longer = op.pushes(start, 7)  # extends the kept rows
    direct = propagate(arena, [[fresh] * 3] * 7, start)
    np.testing.assert_array_equal(longer, direct.transpose(1, 0, 2))
    np.testing.assert_array_equal(short, longer[:, :3])
    monkeypatch.setattr(predictor_module, "PUSH_CACHE_BYTES", 2 * 7 * arena.n_sectors * 8)
    op.pushes(np.array([5, 6, 7]), 7)
    kept = predictor_module._KEPT.entries
    assert sorted(s for token, _, s in kept if token == op._token) == [6, 7]  # oldest dropped
    assert len(kept) == 2  # one budget for every operator of the process
    np.testing.assert_array_equal(op.pushes(np.array([40]), 7)[0], longer[1])


def test_sparse_cached_pushes_are_the_sparse_propagation(monkeypatch):
    monkeypatch.setattr(predictor_module, "DENSE_LIMIT", 0)
    arena = make_arena(width=9, height=8)
    op = Operator(defense_kernel(arena, 6), ("test", "sparse"))
    fresh = Operator(defense_kernel(arena, 6))
    start = np.array([3, 40, 3])
    op.sparse_pushes(start[:1], 2)  # kept, then extended below
    cached = propagate(arena, [[op] * 3] * 6, start)
    direct = propagate(arena, [[fresh] * 3] * 6, start)
    np.testing.assert_array_equal(cached, direct)
    total = propagate(arena, [[op] * 3] * 6, start, total=True)
    np.testing.assert_allclose(total, direct.sum(axis=1), rtol=0, atol=1e-15)
    key, prob = op.sparse_pushes(np.array([40]), 4)[0]
    assert (np.diff(key) > 0).all() and key.max() < 4 * arena.n_sectors
    with pytest.raises(ValueError):  # shared through the arena: read-only
        prob[0] = 1.0
    np.testing.assert_array_equal(prob, direct[:4, 1].ravel()[key])


def test_units_with_stage_varying_operators():
    arena = make_arena()
    a = Operator(defense_kernel(arena))
    b = Operator(velocity_kernel(arena, (0, 1), Team.ATTACKER))
    out = propagate(arena, [[a, b], [b, a]], np.array([0, 6]))
    x0 = np.zeros(49)
    x0[6] = 1.0
    expected = a.matrix @ (b.matrix @ x0)
    assert np.allclose(out[1, 1], expected)


def test_check_refuses_bad_situations():
    from tournament.strategies.predictors import GAlt

    arena = make_arena()
    with pytest.raises(PredictionError, match="predicts attackers, not defenders"):
        GAlt().predict(arena, Situation(np.array([0]), Team.DEFENDER), 3)
    with pytest.raises(PredictionError, match="horizon must be at least 1"):
        GAlt().predict(arena, Situation(np.array([0])), 0)
    with pytest.raises(PredictionError, match="not sectors"):
        GAlt().predict(arena, Situation(np.array([99])), 2)
    with pytest.raises(PredictionError, match="one sector per predicted unit"):
        GAlt().predict(arena, Situation(np.array([0]), enemy_prev=np.array([0, 1])), 2)
