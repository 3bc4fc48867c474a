"""The observation and action encoding shared by the environments and the policy strategy."""

from __future__ import annotations

import numpy as np

from tournament.game.team import Team
from tournament.play.encoding import (
    NEAR,
    action_features,
    encode,
    moves,
    n_actions,
    observation_size,
)
from tournament.play.strategy import observe


def test_per_action_features_are_the_destinations_distances(arenas):
    arena = arenas.get("thesis-300")
    own = np.array([arena.sector(3, 3), arena.sector(12, 10), arena.sector(0, 19)])
    enemy = np.array([arena.sector(3, 5), arena.sector(14, 0), arena.sector(0, 0)])
    active = np.array([True, True, False])
    obs = observe(4, own, np.ones(3, bool), enemy, active, enemy, own)
    vectors = encode(arena, obs, arena.max_steps)
    assert vectors.shape == (3, observation_size(arena, Team.DEFENDER))
    assert vectors.dtype == np.float32 and vectors.min() >= 0 and vectors.max() <= 1
    k = n_actions(arena)
    features = action_features(vectors, k)
    assert features.shape == (3, 2, k)
    dz = arena.dist_to_dz
    top = dz[np.isfinite(dz)].max()
    foes = enemy[active]
    for unit, here in enumerate(own):
        for action, (dr, dc) in enumerate(moves(arena)):
            r, c = here // arena.width + dr, here % arena.width + dc
            if not (0 <= r < arena.height and 0 <= c < arena.width):
                r, c = here // arena.width, here % arena.width  # off the grid: stays
            dest = r * arena.width + c
            assert features[unit, 0, action] == np.float32(dz[dest] / top)
            gap = min(max(abs(r - f // arena.width), abs(c - f % arena.width)) for f in foes)
            assert features[unit, 1, action] == np.float32(min(gap, NEAR) / NEAR)
    # The inactive enemy at (0, 0) is ignored: unit 2's nearest is (3, 5), 14 columns away.
    assert features[2, 1, 0] == 1.0
