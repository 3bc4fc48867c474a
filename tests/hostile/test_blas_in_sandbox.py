"""An honest strategy that uses numpy's threaded BLAS plays in the sandbox as in the worker."""

from __future__ import annotations

import pytest

from tests.conftest import plugins_loaded
from tournament.game.team import Team
from tournament.play.simple import play_match
from tournament.plugins.manager import shared_arena_registry, shared_strategy_registry


@pytest.fixture
def products(monkeypatch):
    yield from plugins_loaded(monkeypatch, "tests.hostile.blas_plugin")


@pytest.mark.parametrize("isolation", ["none", "auto"])
def test_a_matrix_product_a_step_plays_normally(products, isolation):
    """A 400 x 400 product a step takes milliseconds, sandboxed too (it hung in the child)."""
    strategies = shared_strategy_registry()
    record = play_match(shared_arena_registry().resolve("small"),
                        strategies.recipe("test-products", Team.DEFENDER),
                        strategies.recipe("drone", Team.ATTACKER), 3, isolation=isolation,
                        time_limit=5.0)
    assert record.status == "normal", record.message
