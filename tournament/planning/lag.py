"""Lag compensation: where a team's units are headed when its observations arrive late.

On the Cornell engine the state reaches a team after the network's latency and its orders
reach the robots later still, so a robot is seen where an order of some steps ago put it.
A strategy knows what it sent: ``OrdersInFlight`` keeps its last orders, measures how many
steps the observations lag behind them, and says where each unit is headed. On the simple
engine every unit is seen where the last order put it, so the lag is 0 and nothing changes.
"""

from __future__ import annotations

import numpy as np

from tournament.game.arena import Arena

LAG_MEMORY = 8
"""Orders kept to tell how many steps the observations lag."""
LAGS = ("none", "orders")
"""A planner's lag compensation: plan from the units as seen, or as the orders in flight
will place them."""


class OrdersInFlight:
    """A team's last ``LAG_MEMORY`` orders and the lags measured against them."""

    def __init__(self) -> None:
        self.sent: list[np.ndarray] = []
        self.lags: list[int] = []

    def steps_behind(self, seen: np.ndarray) -> int:
        """How many of its own orders the observation lags: k when every unit is seen where
        the order sent k steps ago put it (1 on the simple engine), else 1."""
        for k in range(1, len(self.sent) + 1):
            if np.array_equal(self.sent[-k], seen):
                return k
        return 1

    def plan_from(self, arena: Arena, seen: np.ndarray) -> tuple[np.ndarray, float]:
        """Where to plan each unit from, and how many steps late the observations are.

        Each unit is planned from where the last order sent takes it, unless it is seen
        farther than one move from there (that order was lost: then from where it is seen).
        The lag is the median over the last ``LAG_MEMORY`` steps (one robot held up is not
        the network's lag); 0 before any order was sent."""
        seen = np.asarray(seen, dtype=np.int64)
        if not self.sent or self.sent[-1].shape != seen.shape:
            return seen, 0.0
        sent = self.sent[-1]
        near = arena.is_step(seen, sent)
        self.lags = [*self.lags[-(LAG_MEMORY - 1):], self.steps_behind(seen) - 1]
        return np.where(near, sent, seen), float(np.median(self.lags))

    def remember(self, moves: np.ndarray) -> np.ndarray:
        """Keep the orders sent this step and return them."""
        self.sent = [*self.sent[-(LAG_MEMORY - 1):], np.array(moves, dtype=np.int64)]
        return moves
