"""Arena files: loading, region syntax, and one clear message for every fault."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from tests.conftest import BASE_ARENA, make_arena
from tournament.errors import ArenaError
from tournament.game.arena_file import arena_from_dict, load_arena_file


def test_ids_and_row_col_pairs_name_the_same_sectors():
    by_pair = make_arena(obstacles=[[1, 5], [5, 1]])
    by_id = make_arena(obstacles=[12, 36])
    assert by_pair.obstacles == by_id.obstacles == (12, 36)


def test_rectangles_and_border_regions():
    arena = make_arena(obstacles=[{"rows": [5, 6], "cols": [5, 6]}],
                       attackers={"count": 2, "spawn": [{"border": 1}]})
    assert arena.obstacles == (40, 41, 47, 48)
    # The border ring of a 7 x 7 grid has 24 sectors; three of them are obstacles.
    assert len(arena.attackers.spawn) == 24 - 3


def test_low_energy_zone_ring_and_explicit():
    ring = make_arena(low_energy_zone={"ring": 1})
    assert sorted(ring.low_energy_zone) == [16, 17, 18, 23, 25, 30, 31, 32]
    four = make_arena(neighbourhood=4, low_energy_zone={"ring": 1})
    assert sorted(four.low_energy_zone) == [17, 23, 25, 31]
    explicit = make_arena(low_energy_zone={"sectors": [[1, 1], 9]})
    assert explicit.low_energy_zone == (8, 9)


def test_dz_centre_defaults_to_the_middle_sector():
    arena = make_arena(defense_zone={"sectors": [{"rows": [2, 4], "cols": [2, 4]}]},
                       defenders={"count": 1, "start": [[1, 1]]})
    assert arena.dz_centre == 3 * 7 + 3


def test_file_errors(tmp_path):
    with pytest.raises(ArenaError, match="no such arena file"):
        load_arena_file(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("width = [")
    with pytest.raises(ArenaError, match=r"bad\.toml: is not valid TOML"):
        load_arena_file(bad)


FAULTS = [
    ({"colour": "red"}, "colour", "unknown key"),
    ({"width": "7"}, "width", "must be an integer, not the string '7'"),
    ({"width": 0}, "width", "must be at least 1"),
    ({"width": True}, "width", "must be an integer, not the boolean true"),
    ({"neighbourhood": 6}, "neighbourhood", "must be 4 or 8"),
    ({"max_steps": 2.5}, "max_steps", "must be an integer"),
    ({"defense_zone": {"sectors": [[9, 9]]}}, "defense_zone.sectors[0]", "off the 7 x 7 grid"),
    ({"defense_zone": {"sectors": [49]}}, "defense_zone.sectors[0]", "off the grid"),
    ({"defense_zone": {"sectors": []}}, "defense_zone.sectors", "has no sector"),
    ({"defense_zone": {"sectors": [[3, 3]], "centre": [0, 0]}}, "defense_zone.centre",
     "not in the defense zone"),
    ({"defense_zone": {"sectors": [[3, 3]], "size": 1}}, "defense_zone.size", "unknown key"),
    ({"defense_zone": {"sectors": [{"rows": [1, 9], "cols": [1, 2]}]}},
     "defense_zone.sectors[0].rows", "off the 7 x 7 grid"),
    ({"defense_zone": {"sectors": [{"rows": [3, 1], "cols": [1, 2]}]}},
     "defense_zone.sectors[0].rows", "is after last"),
    ({"obstacles": [[3, 3]]}, "defense_zone.sectors", "is also an obstacle"),
    ({"obstacles": "all"}, "obstacles", "must be a list"),
    ({"low_energy_zone": {"ring": 1, "sectors": [1]}}, "low_energy_zone", "not both"),
    ({"low_energy_zone": {"sectors": [[3, 3]]}}, "low_energy_zone.sectors",
     "in the defense zone"),
    ({"defenders": {"count": 1, "start": [[3, 3]]}}, "defenders.start[0]",
     "inside the defense zone"),
    ({"obstacles": [[2, 3]]}, "defenders.start[0]", "is an obstacle"),
    ({"defenders": {"count": 2, "start": [[2, 3]]}}, "defenders.start",
     "more units (2) than start sectors (1)"),
    ({"defenders": {"count": 1, "start": [[2, 3], [2, 4]]}}, "defenders.start",
     "2 start sectors for 1 units"),
    ({"defenders": {"count": 2, "start": [[2, 3], [2, 3]]}}, "defenders.start[1]",
     "also the start of unit 0"),
    ({"defenders": {"count": 4, "spawn": [{"rows": [0, 0], "cols": [1, 3]}]}},
     "defenders.spawn", "more units (4) than start sectors (3)"),
    ({"defenders": {"count": 1}}, "defenders", "needs 'start'"),
    ({"defenders": {"start": [[2, 3]]}}, "defenders.count", "is missing"),
    ({"defenders": {"count": 1, "start": [[2, 3]], "spawn": [[2, 4]]}}, "defenders",
     "not both"),
    ({"attackers": {"count": 1, "start": [[2, 3]]}}, "attackers.start",
     "overlaps defenders.start"),
    ({"attackers": {"count": 1, "start": [[0, 0]], "speed": 2}}, "attackers.speed",
     "unknown key"),
    ({"obstacles": [[0, 1], [1, 0], [1, 1]]}, "defense_zone",
     "no attacker can reach the defense zone"),
    ({"obstacles": [[0, 1], [1, 0], [1, 1]],
      "attackers": {"count": 2, "start": [[0, 0], [6, 6]]}}, "attackers.start",
     "cannot be reached from sector 0 [0, 0]"),
    ({"attackers": {"count": 1, "paths": [[[0, 0], [2, 2]]]}}, "attackers.paths[0][1]",
     "is not a neighbour of 0 [0, 0]"),
    ({"attackers": {"count": 1, "start": [[0, 0]], "paths": [[[0, 1], [1, 1]]]}},
     "attackers.paths[0][0]", "path starts at 1 [0, 1]"),
    ({"attackers": {"count": 2, "paths": [[[0, 0], [1, 1]], [[0, 2], [1, 1]]]}},
     "attackers.paths[1]", "would both stand on sector 8 [1, 1] at step 1"),
    ({"attackers": {"count": 2, "paths": [[[0, 0]]]}}, "attackers.paths", "1 paths for 2"),
    ({"rules": {"swap_intercepts": "yes"}}, "rules.swap_intercepts", "must be true or false"),
    ({"rules": {"swap": True}}, "rules.swap", "unknown key"),
    ({"rules": {"capture": 1}}, "rules.capture", "must be one of sector, adjacent"),
]


@pytest.mark.parametrize(("overrides", "key", "fault"), FAULTS,
                         ids=[f"{i}-{f[1]}" for i, f in enumerate(FAULTS)])
def test_every_fault_names_file_key_and_fault(overrides, key, fault):
    with pytest.raises(ArenaError) as info:
        make_arena(**overrides)
    err = info.value
    assert err.source == "test.toml"
    assert err.key == key
    assert fault in err.fault
    assert str(err).startswith(f"test.toml: {key}: ")


def test_missing_required_key():
    data = copy.deepcopy(BASE_ARENA)
    del data["defense_zone"]
    with pytest.raises(ArenaError, match=r"test\.toml: defense_zone: is missing"):
        arena_from_dict(data, source="test.toml", default_name="t")


def test_spawn_regions_drop_obstacles_and_the_dz():
    arena = make_arena(defenders={"count": 1, "spawn": [{"rows": [2, 4], "cols": [2, 4]}]},
                       obstacles=[[2, 2]])
    spawn = set(arena.defenders.spawn)
    assert 3 * 7 + 3 not in spawn and 2 * 7 + 2 not in spawn and len(spawn) == 7


def test_spawned_starts_are_sampled_by_the_seed():
    arena = make_arena(attackers={"count": 3, "spawn": [{"border": 1}]})
    a = arena.attackers.sample(np.random.default_rng(1))
    b = arena.attackers.sample(np.random.default_rng(1))
    assert a.tolist() == b.tolist() and len(set(a.tolist())) == 3
    assert set(a.tolist()) <= set(arena.attackers.spawn)


def test_within_is_the_distance_transform_of_scipy_ndimage():
    import numpy as np
    from scipy import ndimage

    from tournament.game.arena_file import within

    rng = np.random.default_rng(1)
    for _ in range(200):
        mask = rng.random(tuple(rng.integers(1, 25, 2))) < rng.choice([0.0, 0.02, 0.1, 0.4])
        moves, eight = int(rng.integers(0, 10)), bool(rng.integers(0, 2))
        near = ndimage.distance_transform_cdt(~mask, metric="chessboard" if eight else
                                              "taxicab")
        assert np.array_equal(within(mask, moves, eight=eight) & ~mask,
                              (near >= 1) & (near <= moves))


def test_long_scripted_paths_are_checked_once_each():
    # Where each path enters the DZ is found once, not at every step of every path (that was
    # quadratic: two paths of 30,000 steps took minutes to load).
    steps = 10_000
    data = {"width": 9, "height": 9, "max_steps": 30, "defense_zone": {"sectors": [[4, 4]]},
            "defenders": {"count": 2, "start": [[3, 4], [5, 4]]},
            "attackers": {"count": 2, "start": [[0, 0], [8, 8]], "paths": [
                [[0, i % 2] for i in range(steps)], [[8, 8 - i % 2] for i in range(steps)]]}}
    arena = arena_from_dict(data, source="long.toml", default_name="long")
    assert [len(p) for p in arena.attackers.paths] == [steps, steps]
