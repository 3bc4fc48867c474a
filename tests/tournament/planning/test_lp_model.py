"""The LP model's sweeps and tables (``tournament.planning.lp_model``), against direct
computations."""

from __future__ import annotations

import numpy as np
import pytest

from tournament import Team
from tournament.planning.lp_model import (
    _free_walk,
    _greedy,
    best_so_far,
    best_to_go,
    kept_moves,
    team_graph,
    type_problem,
)
from tournament.plugins.manager import arena_registry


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


def _path_value(p, path: np.ndarray) -> float:
    """What one unit collects along a local path, move costs charged; asserts it is legal."""
    total = 0.0
    for t in range(len(path) - 1):
        slot = np.flatnonzero(p.region.out[:, path[t]] == path[t + 1])
        assert len(slot), f"no move {path[t]} -> {path[t + 1]} at stage {t}"
        total += p.reward[t, path[t + 1]] - p.out_cost[slot[0], path[t]]
    return total


@pytest.fixture(scope="module")
def crowded():
    """Three defenders near one another, all drawn to one rewarding sector: their best
    paths collide, so the greedy must place them one after the other."""
    arena = arena_registry().get("thesis-300")
    graph = team_graph(arena, Team.DEFENDER)
    free = np.flatnonzero(arena.defender_mask)
    out = []
    for k, target in enumerate(free[::37][:6]):
        near = free[np.argsort(arena.distances_from(np.array([target]), defenders=True)[0, free])]
        starts = near[[3, 5, 8 + k]]
        reward = np.zeros((6, arena.n_sectors))
        reward[:, target] = 1.0
        out.append(type_problem(graph, 6, starts, reward, "bounds", 1.0))
    return out


def test_greedy_plan_is_feasible_and_worth_what_it_claims(problems, crowded):
    walked = 0
    for p in problems + crowded:
        togo, choice = best_to_go(p.reward, p.region.out, p.out_cost)
        lower, paths = _greedy(p, togo, choice)
        assert paths is not None
        for t in range(paths.shape[1]):
            assert len(set(paths[:, t].tolist())) == len(paths), "two units in one sector"
        assert lower == pytest.approx(sum(_path_value(p, path) for path in paths), abs=1e-9)
        assert lower <= togo[0][p.starts].sum() + 1e-9
        walked += lower < togo[0][p.starts].sum() - 1e-9
    assert walked >= 3  # the crowded states did make units give way


def test_free_walk_avoids_closed_sector_stages(crowded):
    found = 0
    for p in crowded:
        togo, choice = best_to_go(p.reward, p.region.out, p.out_cost)
        horizon, m = p.reward.shape
        blocked = np.zeros((horizon + 1, m), dtype=bool)
        here = p.starts[0]
        for t in range(horizon):  # close the first unit's best path to the second
            here = choice[t, here]
            blocked[t + 1, here] = True
        walked = _free_walk(p, togo, blocked, p.starts[1])
        if walked is None:  # a dead end: the greedy then sweeps
            continue
        found += 1
        value, path = walked
        assert path[0] == p.starts[1]
        assert not blocked[np.arange(1, horizon + 1), path[1:]].any()
        assert value == pytest.approx(_path_value(p, path), abs=1e-12)
    assert found >= 3


@pytest.mark.parametrize("arena_name", ["thesis-300", "walls-300", "small"])
def test_the_whole_arena_region_keeps_what_the_cut_region_keeps(arena_name, monkeypatch):
    """A region of most of the arena is planned on all of it, from cached tables: the kept
    sector-stages, the proven plans and the sweeps' values there are the cut region's."""
    from tournament.planning import lp_model
    arena = arena_registry().get(arena_name)
    graph = team_graph(arena, Team.DEFENDER)
    rng = np.random.default_rng(8)
    compared = 0
    for _ in range(15):
        starts = rng.choice(np.flatnonzero(arena.defender_mask), 3, replace=False)
        reward = rng.random((6, arena.n_sectors)) * (rng.random(arena.n_sectors) < 0.3)
        found = {}
        for share in (0.0, 2.0):  # always the whole arena, never
            monkeypatch.setattr(lp_model, "WHOLE_SHARE", share)
            found[share] = type_problem(graph, 6, starts, reward, "bounds", 1.0)
        whole, cut = found[0.0], found[2.0]
        assert whole.region.size == np.count_nonzero(arena.free_mask) >= cut.region.size
        kept = np.zeros((7, arena.n_sectors), bool)
        kept[:, cut.region.sectors] = cut.node
        again = np.zeros_like(kept)
        again[:, whole.region.sectors] = whole.node
        assert np.array_equal(kept, again)
        assert (whole.paths is None) == (cut.paths is None)
        if cut.paths is not None:
            assert np.array_equal(whole.region.sectors[whole.paths], cut.region.sectors[cut.paths])
        value, _ = best_to_go(cut.reward, cut.region.out, cut.out_cost)
        value_whole, _ = best_to_go(whole.reward, whole.region.out, whole.out_cost)
        local = whole.region.local(cut.region.sectors)
        reach = cut.region.first[None, :] <= np.arange(7)[:, None]
        assert np.array_equal(value[reach], value_whole[:, local][reach])
        compared += 1
    assert compared == 15
