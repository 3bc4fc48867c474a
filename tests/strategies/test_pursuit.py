"""Pursuit by a solved capture game: its values against the rules, its play, its lag."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import make_arena
from tournament import Observation, Team
from tournament.game.engine_options import CornellOptions
from tournament.game.rules import validate_orders
from tournament.output.bench import square_arena
from tournament.planning.feedback import route_kernel
from tournament.play.cornell import play_cornell
from tournament.play.simple import play_match
from tournament.strategies.pursuit import MAX_SECTORS, Pursuit, capture_values

ARENA = {"width": 5, "height": 5, "defense_zone": {"sectors": [[2, 2]]},
         "obstacles": [[1, 3]], "low_energy_zone": {"ring": 0},
         "defenders": {"count": 1, "start": [[2, 1]]}, "attackers": {"count": 1,
                                                                      "start": [[0, 0]]}}


def reference_values(arena, kernel, sweeps=100):
    """The capture game solved state by state, the rules written out from docs/game.md."""
    dense = kernel.toarray()
    adjacent = arena.rules.capture == "adjacent"
    ok = np.flatnonzero(arena.defender_mask).tolist()
    free = np.flatnonzero(arena.free_mask).tolist()

    def rc(s):
        return divmod(s, arena.width)

    def caught_at(d, a):
        return d == a or (adjacent and max(abs(rc(d)[0] - rc(a)[0]),
                                           abs(rc(d)[1] - rc(a)[1])) == 1)

    def crossed(d, d1, a, a1):
        return (arena.rules.swap_intercepts and d != d1 and a != a1
                and rc(d)[0] + rc(d1)[0] == rc(a)[0] + rc(a1)[0]
                and rc(d)[1] + rc(d1)[1] == rc(a)[1] + rc(a1)[1])

    value = {(d, a): float(caught_at(d, a)) for d in ok for a in free}
    for _ in range(sweeps):
        new = {}
        for d, a in value:
            if caught_at(d, a) or arena.dz_mask[a]:
                new[d, a] = value[d, a]
                continue
            options = [d] + [int(x) for x in arena.neighbours_of(d) if arena.defender_mask[x]]
            new[d, a] = max(
                sum(p * (1.0 if caught_at(d1, a1) or crossed(d, d1, a, a1) else value[d1, a1])
                    for a1, p in enumerate(dense[a]) if p > 0)
                for d1 in options)
        change = max(abs(new[k] - value[k]) for k in value)
        value = new
        if change < 1e-12:
            return value
    raise AssertionError("the reference did not converge")


@pytest.mark.parametrize("rules", [{}, {"capture": "adjacent"}, {"swap_intercepts": False}])
def test_values_solve_the_capture_game_of_the_rules(rules):
    arena = make_arena(**ARENA, rules=rules)
    kernel = route_kernel(arena, 0.3)
    value = capture_values(arena, kernel)[0]
    for (d, a), v in reference_values(arena, kernel).items():
        assert value[d, a] == pytest.approx(v, abs=1e-7), (d, a)


def test_values_are_probabilities_and_more_rules_catch_more(thesis):
    value = capture_values(thesis, route_kernel(thesis, 0.3))[0]
    ok, free = thesis.defender_mask, thesis.free_mask & ~thesis.dz_mask
    assert value.min() >= 0 and value.max() <= 1
    assert (np.diag(value)[ok] == 1).all()
    assert (value[np.ix_(ok, thesis.dz_mask)] == 0).all()  # infiltrated: too late
    assert np.median(value[np.ix_(ok, free)]) > 0.1
    solved = {}
    for key, rules in (("sector", {}), ("adjacent", {"capture": "adjacent"}),
                       ("no swaps", {"swap_intercepts": False})):
        arena = make_arena(**ARENA, rules=rules)
        solved[key] = capture_values(arena, route_kernel(arena, 0.3))[0]
    assert (solved["adjacent"] >= solved["sector"] - 1e-12).all()
    assert (solved["no swaps"] <= solved["sector"] + 1e-12).all()
    assert (solved["adjacent"] > solved["sector"]).any()
    assert (solved["no swaps"] < solved["sector"]).any()


def test_lag_compensation_changes_nothing_on_the_simple_engine(thesis, strategies):
    for attacker in ("scripted", "drone"):
        records = [play_match(thesis, strategies.create(f"pursuit:lag={lag}"),
                              strategies.create(attacker), 3) for lag in ("none", "orders")]
        assert records[0].defender_positions == records[1].defender_positions
        assert records[0].events == records[1].events


def test_intercepts_scripted_paths_with_and_without_latency(thesis, strategies):
    simple = [play_match(thesis, strategies.create("pursuit"), strategies.create("scripted"),
                         seed) for seed in range(20)]
    caught = [sum(e.kind == "interception" for e in r.events) for r in simple]
    assert np.mean(caught) >= 2.8  # assign: 2.9-3.0 on the simple engine

    def late(spec, seed):
        record = play_cornell(thesis, strategies.create(spec), strategies.create("scripted"),
                              seed, CornellOptions(latency=0.5), time_limit=None,
                              keep_trajectories=False)
        return sum(e.kind == "interception" for e in record.events)

    seeds = range(20)
    compensated = [late("pursuit", s) for s in seeds]
    blind = [late("pursuit:lag=none", s) for s in seeds]
    assert np.mean(compensated) >= 2.5  # the lag goal; 2.80 over 400 seeds
    assert np.mean(compensated) > np.mean(blind) + 0.5


def test_a_defender_with_no_chance_closes_in():
    arena = make_arena(width=9, height=9, defense_zone={"sectors": [[8, 8]]},
                       defenders={"count": 1, "start": [[0, 0]]},
                       attackers={"count": 1, "start": [[7, 7]]})
    pursuit = Pursuit(wander=0.0)  # straight in: no chance at all
    pursuit.start(arena, Team.DEFENDER, np.random.default_rng(0))
    own, enemy = np.array([0]), np.array([arena.sector(7, 7)])
    assert pursuit.value[0, enemy[0]] == 0  # it gets in before any defender can be there
    obs = Observation(0, own, np.ones(1, bool), enemy, np.ones(1, bool), enemy, own)
    nxt = pursuit.step(obs)
    assert nxt.tolist() == [arena.sector(1, 1)]


def test_belief_follows_the_walk(thesis):
    pursuit = Pursuit(wander=0.3)
    pursuit.start(thesis, Team.DEFENDER, np.random.default_rng(0))
    here = np.array([thesis.sector(0, 5), thesis.sector(14, 19)])
    assert (pursuit.belief(here, 0) == np.eye(thesis.n_sectors)[here]).all()
    once = pursuit.belief(here, 1)
    kernel = route_kernel(thesis, 0.3).toarray()
    assert np.allclose(once, kernel[here])
    assert np.allclose(pursuit.belief(here, 2), kernel[here] @ kernel)


def test_values_are_solved_once_per_arena(thesis):
    first, second = Pursuit(), Pursuit()
    for p in (first, second):
        p.start(thesis.replica(), Team.DEFENDER, np.random.default_rng(0))
    assert np.shares_memory(first.value, second.value)
    with pytest.raises(ValueError):
        first.value[0, 0] = 0.5  # sealed: one match cannot change another's table


def test_refuses_arenas_too_large_and_bad_parameters(strategies):
    big = square_arena(40)
    assert big.n_sectors > MAX_SECTORS
    message = Pursuit().check_arena(big, big.max_steps)
    assert message and str(MAX_SECTORS) in message and "1600" in message
    with pytest.raises(ValueError, match="1600"):
        Pursuit().start(big, Team.DEFENDER, np.random.default_rng(0))
    for params, word in (({"wander": 1.5}, "wander"), ({"lag": "late"}, "lag"),
                         ({"lead": -1.0}, "lead")):
        with pytest.raises(ValueError, match=word):
            Pursuit(**params)


def test_pairs_each_defender_with_one_attacker(thesis):
    pursuit = Pursuit()
    pursuit.start(thesis, Team.DEFENDER, np.random.default_rng(0))
    own = np.array([thesis.sector(7, 5), thesis.sector(7, 14), thesis.sector(2, 9)])
    enemy = np.array([thesis.sector(7, 1), thesis.sector(7, 18), thesis.sector(0, 9)])
    obs = Observation(0, own, np.ones(3, bool), enemy, np.ones(3, bool), enemy, own)
    nxt = pursuit.step(obs)
    # each defender steps towards the attacker on its side, not all towards one
    for d in range(3):
        assert thesis.grid_gap(nxt[d], enemy[d]) < thesis.grid_gap(own[d], enemy[d])


def test_orders_never_clash_as_the_units_are_seen(arenas):
    # found by random states: defender 2's order was lost, so it is planned from where it
    # is seen, sector 63, where defender 3's last order takes it; both then hold 63
    dlp = arenas.get("dlp-9v4")
    pursuit = Pursuit()
    pursuit.start(dlp, Team.DEFENDER, np.random.default_rng(0))
    pursuit.orders.remember(np.array([71, 9, 48, 68, 67, 37, 57, 65, 80]))
    pursuit.orders.remember(np.array([17, 12, 87, 63, 28, 98, 44, 86, 38]))
    seen = np.array([31, 93, 63, 73, 81, 0, 93, 97, 72])
    enemy, active = np.array([50, 57, 58, 82]), np.array([True, True, False, True])
    obs = Observation(8, seen, np.ones(9, bool), enemy, active, enemy, seen)
    orders = pursuit.step(obs)
    validate_orders(dlp, Team.DEFENDER, seen, np.ones(9, bool), orders, one_move=False)
