"""The shipped arenas load after install and match the thesis's set-up."""

from __future__ import annotations

import numpy as np


def test_shipped_arenas_are_registered_and_valid(arenas):
    assert {"thesis-300", "small", "walls-300"} <= set(arenas.names())
    for name in arenas.names():
        arena = arenas.get(name)
        assert arena.name == name
        starts = list(arena.attackers.spawn or arena.attackers.start)
        assert np.isfinite(arena.dist_to_dz[starts]).all()


def test_thesis_300_is_the_chapter_5_setup(thesis):
    assert thesis.n_sectors == 300 and (thesis.width, thesis.height) == (20, 15)
    assert thesis.defenders.count == thesis.attackers.count == 3
    r, c = thesis.coords(thesis.dz_centre)
    assert abs(r - 7) <= 1 and abs(c - 9.5) <= 1  # the DZ at the centre of the field
    spawn_r, spawn_c = thesis.coords(np.array(thesis.attackers.spawn))
    on_edge = (spawn_r == 0) | (spawn_r == 14) | (spawn_c == 0) | (spawn_c == 19)
    assert on_edge.all()
    assert (thesis.dist_to_dz[list(thesis.defenders.start)] == 1).all()  # next to the DZ


def test_walls_arena_has_obstacles_and_paths(arenas):
    walls = arenas.get("walls-300")
    assert len(walls.obstacles) > 10 and walls.attackers.paths is not None


def test_on_dlp_9v4_defenders_that_stay_guard_every_way_into_the_base(arenas):
    """Under capture in any neighbour, an attacker entering the base comes from one of its
    free neighbours, and each of those is next to a defender standing where it starts: no
    attack can get past defenders that stay (README, cost-to-go)."""
    arena = arenas.get("dlp-9v4")
    assert arena.rules.capture == "adjacent"
    base = np.flatnonzero(arena.dz_mask)
    ways_in = np.setdiff1d(np.concatenate([arena.neighbours_of(s) for s in base]), base)
    assert len(ways_in) > 0
    defenders = np.array(arena.defenders.start)
    guarded = arena.is_step(ways_in[:, None], defenders[None, :]).any(axis=1)
    assert guarded.all()
