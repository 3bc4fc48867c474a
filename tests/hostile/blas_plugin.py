"""A one-file plugin for the sandbox's tests: an honest strategy that multiplies matrices."""

from __future__ import annotations

from tournament import Observation, Strategy, hookimpl


class Products(Strategy):
    """Stays; each step, one product of two 400 x 400 matrices (numpy's BLAS, which uses
    its own threads for it)."""

    name = "test-products"

    def start(self, arena, team, rng):
        self.a = rng.random((400, 400))

    def step(self, obs: Observation):
        float((self.a @ self.a).sum())
        return obs.own


@hookimpl
def register_strategies(register):
    register(Products)
