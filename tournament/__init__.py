"""RoboFlag strategy tournaments: arenas, a game engine and strategy plugins."""

from __future__ import annotations

import pluggy

__version__ = "0.1.0"

hookimpl = pluggy.HookimplMarker("tournament")
"""Marker for hook implementations in a tournament plugin (see ``tournament.hookspecs``)."""

from tournament.arena import Arena, Rules, TeamSetup  # noqa: E402
from tournament.errors import ArenaError, SpecError, TournamentError  # noqa: E402
from tournament.params import Configurable, Parameter  # noqa: E402
from tournament.strategy import Decision, Observation, Strategy, Team  # noqa: E402

__all__ = [
    "Arena",
    "ArenaError",
    "Configurable",
    "Decision",
    "Observation",
    "Parameter",
    "Rules",
    "SpecError",
    "Strategy",
    "Team",
    "TeamSetup",
    "TournamentError",
    "__version__",
    "hookimpl",
]
