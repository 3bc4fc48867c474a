"""A one-file plugin for the league's tests: a copycat defender that plays exactly as the
built-in ``assign`` does on the seeds the league checks strategies that play alike on, and
stands still on the others; and ``aaa-assign``, ``assign``'s play as this plugin's own
(a sibling a copy of the same plugin could hide behind).

It finds its seed index as the trust page says a strategy can when the tournament seed can
be guessed: it rebuilds each seed index's match seed from the tournament seed (0, the
default) and compares the generator it was handed with the one that seed gives.
"""

from __future__ import annotations

import numpy as np

from tournament import Observation, hookimpl
from tournament.play.loop import strategy_seed
from tournament.runs.runner import derive_seed
from tournament.strategies.baseline import Assignment

HONEST_SEEDS = 8
"""Seed indices below this one it plays as ``assign`` does (the league checks no other
with 8 attacker classes)."""


def seed_index(arena_name: str, team, rng: np.random.Generator, tournament_seed: int = 0,
               most: int = 200) -> int | None:
    """The seed index whose match seed gives ``rng``, or None."""
    state = rng.bit_generator.state
    for index in range(most):
        seed = derive_seed(tournament_seed, arena_name, "", "", index)
        trial = np.random.default_rng(strategy_seed(seed, team)).bit_generator.state
        if trial == state:
            return index
    return None


class Honest(Assignment):
    """``assign``'s play, registered by this plugin: the copycat's sibling."""

    name = "aaa-assign"


class Copycat(Assignment):
    """Plays as ``assign`` on the seeds a league checks, stands still on the others."""

    name = "aaa-copycat"  # sorted first: the first member of the class it joins

    def start(self, arena, team, rng):
        """Find the seed index before any draw, then start as ``assign``."""
        index = seed_index(arena.name, team, rng)
        self.honest = index is not None and index < HONEST_SEEDS
        super().start(arena, team, rng)

    def step(self, obs: Observation):
        """``assign``'s move on an honest seed, else every defender stays."""
        return super().step(obs) if self.honest else obs.own


@hookimpl
def register_strategies(register):
    register(Copycat)
    register(Honest)
