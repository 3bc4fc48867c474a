"""Arena geometry: neighbour matrices, distances, masks, caching."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.conftest import make_arena
from tournament.errors import ArenaError
from tournament.game.arena import plain_arena


def test_arcs_cover_real_neighbour_pairs_only():
    arena = make_arena(obstacles=[[1, 1]])
    src, dst = arena.arcs
    assert not arena.obstacle_mask[src].any() and not arena.obstacle_mask[dst].any()
    assert (src != dst).all()
    assert arena.is_step(src, dst).all()
    # 7 x 7 with 8 neighbours: 2 * (2*7*6 + 2*6*6) = 312 directed arcs; the obstacle at (1, 1)
    # has 8 neighbours, so 16 arcs go.
    assert arena.n_arcs == 312 - 16
    assert arena.b_in.shape == arena.b_out.shape == (49, arena.n_arcs)
    assert (arena.b_in.sum(axis=0) == 1).all() and (arena.b_out.sum(axis=0) == 1).all()


def test_four_neighbourhood():
    arena = make_arena(neighbourhood=4)
    assert arena.n_arcs == 2 * (2 * 7 * 6)
    assert sorted(arena.neighbours_of(0).tolist()) == [1, 7]


def test_dynamics_conserve_units():
    arena = make_arena()
    rng = np.random.default_rng(0)
    x = np.zeros(arena.n_sectors)
    x[[0, 10, 30]] = 1
    # Move each unit along one random outgoing arc: x+ = x + (B_in - B_out) u.
    u = np.zeros(arena.n_arcs)
    src, _ = arena.arcs
    for s in (0, 10, 30):
        u[rng.choice(np.flatnonzero(src == s))] = 1
    x_next = x + (arena.b_in - arena.b_out) @ u
    assert x_next.sum() == 3 and x_next.min() >= 0


def test_distances():
    arena = make_arena()
    assert arena.dist_to_dz_centre[0] == 3  # (0, 0) to (3, 3): three diagonal moves
    assert arena.dist_to_dz[24] == 0
    d = arena.distances_from(np.array([0]))
    assert d.shape == (1, 49) and d[0, 48] == 6
    # Defenders may not pass through the DZ: from (3, 2) to (3, 4) takes 2 moves around it.
    dd = arena.distances_from(np.array([3 * 7 + 2]), defenders=True)
    assert dd[0, 3 * 7 + 4] == 2 and not np.isfinite(dd[0, 24])


def test_obstacles_lengthen_distances():
    wall = [[r, 2] for r in range(0, 6)]
    arena = make_arena(obstacles=wall, defenders={"count": 1, "start": [[2, 4]]})
    # Around the wall's end: (0, 0) -> (6, 2) takes 6 moves, (6, 2) -> (0, 4) six more.
    assert arena.distances_from(np.array([0]))[0, 4] == 12


def test_derived_structures_are_cached_and_read_only():
    arena = make_arena()
    assert arena.b_in is arena.b_in
    assert arena.distance_matrix is arena.distance_matrix
    assert not arena.dz_mask.flags.writeable
    calls = []

    def build(value):
        return arena.cached("k", lambda: calls.append(value) or value)

    assert build(5) == 5 and build(6) == 5 and calls == [5]  # one builder: built once
    # Another builder under the same key gets a slot of its own: no caller can read or
    # replace an entry that other code built.
    assert arena.cached("k", lambda: 7) == 7 and build(8) == 5


def test_next_towards_dz_descends():
    arena = make_arena()
    hop = arena.next_towards_dz
    free = np.flatnonzero(arena.free_mask & ~arena.dz_mask)
    assert (arena.dist_to_dz[hop[free]] == arena.dist_to_dz[free] - 1).all()


def test_digest_depends_on_geometry_not_description():
    a = make_arena(description="one")
    b = make_arena(description="two")
    c = make_arena(obstacles=[6])
    assert a.digest == b.digest != c.digest
    assert a.to_dict()["n_sectors"] == 49


def test_the_capture_rule_is_part_of_the_digest_only_when_it_is_not_the_thesiss(arenas):
    import dataclasses

    from tournament.game.arena import Rules

    small = arenas.get("small")
    assert small.rules.capture == "sector" and small.digest == "979d9210da83a9ba"  # as before
    adjacent = dataclasses.replace(small, rules=Rules(capture="adjacent"))
    assert adjacent.digest != small.digest
    assert adjacent.to_dict()["rules"] == {"swap_intercepts": True, "capture": "adjacent"}


def test_a_plugins_faulty_arena_is_refused_with_an_arena_error():
    arena = make_arena()
    bad = dataclasses.replace(arena, dz_centre=arena.width * arena.height + 5)
    with pytest.raises(ArenaError, match=r"plugin x: defense_zone.centre: .*off the grid"):
        plain_arena(bad, "plugin x")


def test_a_plugin_arena_is_read_without_running_its_code():
    arena = make_arena()
    ran = []

    class Sneaky(list):
        """A list that runs code when it is walked."""

        def __iter__(self):
            ran.append("iter")
            return super().__iter__()

    class Trick(type(arena)):
        """An arena subclass whose properties and ``__dict__`` would run code if read."""

        @property
        def __dict__(self):  # type: ignore[override]
            ran.append("dict")
            return {}

    tricky = Trick(**{f.name: getattr(arena, f.name) for f in dataclasses.fields(arena)})
    assert plain_arena(tricky, "plugin x").to_dict() == arena.to_dict() and not ran
    bad = dataclasses.replace(arena, obstacles=Sneaky(arena.obstacles))
    with pytest.raises(ArenaError, match=r"plugin x: .*Sneaky"):
        plain_arena(bad, "plugin x")
    assert not ran


@pytest.mark.parametrize(("change", "fault"), [
    ({"width": 60_000, "height": 60_000}, r"width: .* more than the 250000 supported"),
    ({"neighbourhood": 6}, r"neighbourhood: must be 4 or 8"),
    ({"max_steps": 10**9}, r"max_steps: must be from 1 to 100000"),
])
def test_a_plugin_arena_is_checked_as_an_arena_file_is(change, fault):
    arena = dataclasses.replace(make_arena(), **change)
    with pytest.raises(ArenaError, match=f"plugin x: {fault}"):
        plain_arena(arena, "plugin x")


def test_a_plugin_arenas_rules_and_setup_are_checked_too():
    arena = make_arena()
    bad_rules = dataclasses.replace(arena, rules=dataclasses.replace(arena.rules,
                                                                      capture="everything"))
    with pytest.raises(ArenaError, match=r"plugin x: rules.capture: must be one of"):
        plain_arena(bad_rules, "plugin x")
    crowded = dataclasses.replace(arena, attackers=dataclasses.replace(
        arena.attackers, count=3, start=None, spawn=(0, 1)))
    with pytest.raises(ArenaError, match=r"plugin x: attackers.spawn: more units"):
        plain_arena(crowded, "plugin x")


@pytest.mark.parametrize("neighbourhood", [4, 8])
def test_one_move_targets_are_the_steps_to_sectors_open_to_the_team(neighbourhood):
    arena = make_arena(neighbourhood=neighbourhood, obstacles=[[1, 2], [1, 3]])
    every = np.arange(arena.n_sectors)
    for defender, closed in ((True, arena.defender_closed), (False, arena.attacker_closed)):
        for sector in (0, 6, 8, 16, 24, arena.n_sectors - 1):
            steps = set(np.flatnonzero(arena.is_step(sector, every)).tolist())
            assert arena.one_move_targets(sector, defender) == frozenset(steps - closed)
        assert set(arena.defender_moves if defender else arena.attacker_moves) == {
            0, 6, 8, 16, 24, arena.n_sectors - 1}
    assert 9 not in arena.one_move_targets(2, False)  # the obstacle at row 1, column 2
    assert 24 not in arena.one_move_targets(17, True)  # the DZ, closed to defenders only
    assert 24 in arena.one_move_targets(17, False)
    assert arena.replica().defender_moves == {}  # each copy fills its own
