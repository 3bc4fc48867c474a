"""A linear policy over the environments' encoding: each action's score is the unit's
observation (plus a bias) times a weight column; the best legal action is taken."""

from __future__ import annotations

import numpy as np


def scores(weights: np.ndarray, observations: np.ndarray) -> np.ndarray:
    """(units, actions) scores; ``weights`` is (observation size + 1, actions)."""
    return observations @ weights[:-1] + weights[-1]


def linear(params: dict[str, np.ndarray]):
    """The policy of saved weights (``params["weights"]``)."""
    weights = params["weights"]

    def act(observations: np.ndarray, masks: np.ndarray) -> np.ndarray:
        return np.where(masks > 0, scores(weights, observations), -np.inf).argmax(axis=1)

    return act
