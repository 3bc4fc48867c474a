"""Scripted attackers: paths, drones, random walks."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import make_arena
from tournament.errors import SpecError
from tournament.play.simple import play_match
from tournament.strategies.scripted import Drone, RandomWalk, ScriptedPath


def test_arena_paths_are_followed_exactly(arenas, strategies):
    arena = arenas.get("walls-300")
    record = play_match(arena, strategies.create("stay"), ScriptedPath(), 0)
    assert record.status == "normal"
    for i, path in enumerate(arena.attackers.paths):
        walked = [row[i] for row in record.attacker_positions]
        assert walked[: len(path)] == list(path)[: len(walked)]
    assert record.outcome.infiltrations == 3  # stay defenders never block these paths


def test_source_arena_needs_arena_paths(thesis, strategies):
    record = play_match(thesis, strategies.create("stay"), ScriptedPath(source="arena"), 0)
    assert record.status == "strategy_error" and "has no attackers.paths" in record.message


def test_generated_paths_reach_the_dz_and_depend_on_the_seed(thesis, strategies):
    walks = []
    for seed in (1, 2):
        record = play_match(thesis, strategies.create("stay"),
                            ScriptedPath(source="generated"), seed)
        assert record.outcome.infiltrations + record.outcome.interceptions == 3
        walks.append(record.attacker_positions)
    assert walks[0] != walks[1]


def test_no_wander_means_shortest_paths(thesis, strategies):
    record = play_match(thesis, strategies.create("stay"), ScriptedPath(wander=0.0), 3)
    start = np.array(record.attacker_positions[0])
    infiltrated = [e for e in record.events if e.kind == "infiltration"]
    for e in infiltrated:
        assert e.step == thesis.dist_to_dz[start[e.attacker]]


def test_wander_must_be_a_probability(strategies):
    with pytest.raises(SpecError, match="wander"):
        strategies.create("scripted:wander=2")


def test_drone_moves_in_a_straight_line_at_constant_speed(strategies):
    arena = make_arena(width=9, height=9, defense_zone={"sectors": [[4, 8]]},
                       defenders={"count": 1, "start": [[0, 0]]},
                       attackers={"count": 1, "start": [[4, 0]]}, max_steps=30)
    record = play_match(arena, strategies.create("stay"), Drone(speed=1.0), 0)
    walked = [row[0] for row in record.attacker_positions]
    assert walked == [4 * 9 + c for c in range(9)]
    slow = play_match(arena, strategies.create("stay"), Drone(speed=0.5), 0)
    # The point at t * 0.5 sectors; ties in rounding go towards the DZ, so col 8 at step 15.
    assert slow.outcome.infiltrations == 1 and slow.steps == 15


def test_drone_drill_against_stay(thesis, strategies):
    record = play_match(thesis, strategies.create("stay"), Drone(), 7)
    assert record.outcome.infiltrations + record.outcome.interceptions == 3
    assert record.steps <= 12  # every edge sector is at most 10 moves from the DZ centre


def test_random_walk_follows_the_kernel(thesis, strategies):
    # With many matches, first moves from one start follow (4.34): moves closer to the DZ are
    # more likely than moves away.
    from tournament.planning.feedback import defense_kernel

    kernel = defense_kernel(thesis).toarray()
    start = thesis.attackers.spawn[0]
    counts: dict[int, int] = {}
    for seed in range(400):
        walker = RandomWalk()
        walker.start(thesis, walker.teams[0], np.random.default_rng(seed))
        from tournament import Observation

        own = np.array([start])
        obs = Observation(0, own, np.array([True]), np.array([150]), np.array([True]),
                          np.array([150]), own)
        nxt = int(walker.step(obs)[0])
        counts[nxt] = counts.get(nxt, 0) + 1
    for sector, n in counts.items():
        assert kernel[start, sector] > 0
        assert abs(n / 400 - kernel[start, sector]) < 0.08
