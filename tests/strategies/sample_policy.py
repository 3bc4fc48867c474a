"""Policies for the policy-strategy tests, loaded by module path as a user's would be."""

from __future__ import annotations

import time

import numpy as np


def stay(observations: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """Every unit stays (action 0)."""
    return np.zeros(len(observations), dtype=np.int64)


def linear(params: dict[str, np.ndarray]):
    """A linear policy over the observation: the best-scoring legal action."""
    weights = params["w"]

    def act(observations: np.ndarray, masks: np.ndarray) -> np.ndarray:
        scores = observations @ weights
        return np.where(masks > 0, scores, -np.inf).argmax(axis=1)

    return act


def slow(observations: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """Sleeps past any reasonable time limit."""
    time.sleep(30)
    return np.zeros(len(observations), dtype=np.int64)


def east(observations: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """Every unit steps east when it may (the action after staying that moves column + 1)."""
    return np.where(masks[:, 5] > 0, 5, 0)
