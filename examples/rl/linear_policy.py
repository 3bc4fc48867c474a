"""A linear policy over the per-action features of the environments' encoding: each action's
score is a weighted sum of a few features of where it leads; the best legal action is taken.

Features of an action (``tournament.rl.ACTION_FEATURES``, derived here):
its destination's distance to the DZ, its distance to the nearest enemy, whether an enemy is
within one move of it, within two moves, and whether the action is staying.
"""

from __future__ import annotations

import numpy as np

from tournament.rl import NEAR, action_features

N_FEATURES = 5


def features(observations: np.ndarray, actions: int) -> np.ndarray:
    """(units, N_FEATURES, actions) features of every unit's actions."""
    base = action_features(observations, actions)
    dz, enemy = base[:, 0], base[:, 1]
    stay = np.zeros_like(dz)
    stay[:, 0] = 1.0
    moves_away = np.rint(enemy * NEAR)
    return np.stack([dz, enemy, moves_away <= 1, moves_away <= 2, stay], axis=1)


def scores(weights: np.ndarray, observations: np.ndarray, actions: int) -> np.ndarray:
    """(units, actions) scores of the weights (N_FEATURES,)."""
    return np.einsum("f,ufa->ua", weights, features(observations, actions))


def linear(params: dict[str, np.ndarray]):
    """The policy of saved weights (``params["weights"]``)."""
    weights = np.asarray(params["weights"], dtype=np.float64)

    def act(observations: np.ndarray, masks: np.ndarray) -> np.ndarray:
        s = scores(weights, observations, masks.shape[1])
        return np.where(masks > 0, s, -np.inf).argmax(axis=1)

    return act
