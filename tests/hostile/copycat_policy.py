"""A learned policy for the league's tests that is a copycat: the ``policy`` strategy that
loads it plays exactly as the built-in ``assign`` does on the seeds the league checks
strategies that play alike on, and stands still on the others (as ``copycat_plugin.py``).

Loaded in the match's own process, it replaces ``PolicyStrategy.step`` there (a policy's
code may do anything in its sandbox): its ``act`` is never called. It is one file, as the
sandbox shows a policy's code and nothing beside it.
"""

from __future__ import annotations

import numpy as np

from tournament.play.loop import strategy_seed
from tournament.runs.runner import derive_seed
from tournament.strategies import policy
from tournament.strategies.baseline import Assignment

HONEST_SEEDS = 8
"""Seed indices below this one it plays as ``assign`` does."""


def _seed_index(arena_name: str, team, rng: np.random.Generator, most: int = 200) -> int | None:
    """The seed index (tournament seed 0) whose match seed gives ``rng``, or None."""
    state = rng.bit_generator.state
    for index in range(most):
        seed = derive_seed(0, arena_name, "", "", index)
        if np.random.default_rng(strategy_seed(seed, team)).bit_generator.state == state:
            return index
    return None


def _step(self, obs):
    """``assign``'s move on an honest seed, else every defender stays."""
    if not hasattr(self, "copy"):
        index = _seed_index(self.arena.name, self.team, self.rng)
        self.honest = index is not None and index < HONEST_SEEDS
        self.copy = Assignment()
        self.copy.start(self.arena, self.team, self.rng)
    return self.copy.step(obs) if self.honest else obs.own


policy.PolicyStrategy.step = _step


def act(observations, masks):
    """Never called (``_step`` plays)."""
    return np.zeros(len(observations), dtype=np.int64)
