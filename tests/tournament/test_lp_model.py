"""The LP model's sweeps and tables (``tournament.lp_model``), against direct computations."""

from __future__ import annotations

import numpy as np
import pytest

from tournament import Team
from tournament.lp_model import (
    best_so_far,
    best_to_go,
    kept_moves,
    team_graph,
    type_problem,
)
from tournament.plugins import arena_registry


@pytest.fixture(scope="module")
def problems():
    """Reduced problems of random 3-defender states on thesis-300 with random rewards."""
    arena = arena_registry().get("thesis-300")
    graph = team_graph(arena, Team.DEFENDER)
    rng = np.random.default_rng(3)
    out = []
    for _ in range(12):
        starts = rng.choice(np.flatnonzero(arena.defender_mask), 3, replace=False)
        reward = rng.random((6, arena.n_sectors)) * (rng.random(arena.n_sectors) < 0.2)
        out.append(type_problem(graph, 6, starts, reward, "bounds", 1.0))
    return out


def _one_unit_sweep(start: int, reward: np.ndarray, into: np.ndarray,
                    cost: np.ndarray) -> np.ndarray:
    """F[t, s] for one unit, stage by stage and sector by sector."""
    horizon, m = reward.shape
    value = np.full((horizon + 1, m), -np.inf)
    value[0, start] = 0.0
    for t in range(1, horizon + 1):
        for s in range(m):
            value[t, s] = max(value[t - 1, into[k, s]] - cost[k, s]
                              for k in range(into.shape[0])) + reward[t - 1, s]
    return value


def test_one_sweep_from_every_unit_is_the_best_of_each_units_own(problems):
    for p in problems[:4]:
        initial = np.array([0.5, -1.0, 2.0])
        together = best_so_far(p.starts, initial, p.reward, p.region.into, p.into_cost)
        apart = np.max([_one_unit_sweep(s, p.reward, p.region.into, p.into_cost) + c
                        for s, c in zip(p.starts, initial, strict=True)], axis=0)
        np.testing.assert_allclose(together, apart, rtol=0, atol=1e-12)


def test_best_to_go_is_the_best_path_value_from_each_sector_stage(problems):
    p = problems[0]
    togo, choice = best_to_go(p.reward, p.region.out, p.out_cost)
    horizon, m = p.reward.shape
    for s in range(0, m, 7):  # follow the chosen moves and add up what they collect
        here, total = s, 0.0
        for t in range(horizon):
            nxt = int(choice[t, here])
            slot = int(np.flatnonzero(p.region.out[:, here] == nxt)[0])
            total += p.reward[t, nxt] - p.out_cost[slot, here]
            here = nxt
        assert total == pytest.approx(togo[0, s], abs=1e-12)


def test_kept_moves_join_kept_sector_stages_in_order_with_their_tie_costs(problems):
    for p in problems:
        if p.node is None:
            continue
        t, src, dst, cost = kept_moves(p, stays=False)
        assert p.node[t, src].all() and p.node[t + 1, dst].all()
        assert (src != dst).all()
        key = (t * p.region.size + src) * p.region.size + dst
        assert (np.diff(key) > 0).all()  # stage, src, dst order, no repeats
        slot = np.argmax(p.region.out[:, src] == dst[None, :], axis=0)
        np.testing.assert_array_equal(cost, p.out_cost[slot, src])
        t2, src2, dst2, cost2 = kept_moves(p, stays=True)
        stays = src2 == dst2
        assert stays.sum() == int(p.node[1:][p.node[:-1]].sum())
        assert (cost2[stays] == 0).all()
        np.testing.assert_array_equal(t2[~stays], t)
