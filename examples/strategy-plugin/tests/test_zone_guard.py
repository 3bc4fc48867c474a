"""Tests of the zone-guard defender (run from this folder: pytest)."""

from __future__ import annotations

import numpy as np
from roboflag_example.zone_guard import ZoneGuard

from tournament import arena_registry, play_match
from tournament.testing import check_strategy


def test_it_conforms_to_what_a_tournament_expects():
    report = check_strategy(ZoneGuard, max_steps=20)  # every shipped arena, in its own process
    assert report.ok, report.text()


def test_meeting_points_are_on_the_low_energy_zone():
    arena = arena_registry().get("thesis-300")
    guard = ZoneGuard()
    guard.start(arena, guard.teams[0], np.random.default_rng(0))
    for sector in (0, 19, 280, 299):
        assert arena.lz_mask[guard.meeting_point(sector)]


def test_it_plays_and_beats_standing_still():
    def infiltrations(defender):
        return np.mean([play_match("thesis-300", defender, "drone", seed).outcome.infiltrations
                        for seed in range(10)])

    assert infiltrations(ZoneGuard()) < infiltrations("stay")
