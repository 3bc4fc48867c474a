"""Tests of the zone-guard defender (run from this folder: pytest)."""

from __future__ import annotations

import numpy as np
from roboflag_example.zone_guard import ZoneGuard

from tournament.engine import play_match
from tournament.plugins import arena_registry, strategy_registry


def test_meeting_points_are_on_the_low_energy_zone():
    arena = arena_registry().get("thesis-300")
    guard = ZoneGuard()
    guard.start(arena, guard.teams[0], np.random.default_rng(0))
    for sector in (0, 19, 280, 299):
        assert arena.lz_mask[guard.meeting_point(sector)]


def test_it_plays_and_beats_standing_still():
    arena = arena_registry().get("thesis-300")
    strategies = strategy_registry()

    def infiltrations(defender):
        return np.mean([play_match(arena, defender(), strategies.create("drone"), s)
                        .outcome.infiltrations for s in range(10)])

    assert infiltrations(ZoneGuard) < infiltrations(lambda: strategies.create("stay"))
