"""Benchmarks run on built-in plugins only, like the tests; fixtures several suites share."""

from __future__ import annotations

import os

import pytest

os.environ["TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD"] = "1"


@pytest.fixture(scope="session")
def grid_100():
    """A 100 x 100 arena, the DZ at its centre, three defenders around it."""
    from tournament.game.arena_file import arena_from_dict

    return arena_from_dict({
        "width": 100, "height": 100, "max_steps": 200,
        "defense_zone": {"sectors": [{"rows": [48, 51], "cols": [48, 51]}]},
        "defenders": {"count": 3, "start": [[45, 45], [55, 55], [45, 55]]},
        "attackers": {"count": 3, "spawn": [{"border": 10}]},
    }, source="benchmark", default_name="grid-100")
