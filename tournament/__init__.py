"""RoboFlag strategy tournaments: arenas, a game engine and strategy plugins.

This module is the public face: everything a strategy, predictor, arena or learning-agent
author needs is importable from ``tournament`` (and from the documented public modules
``tournament.testing`` and ``tournament.rl``). Other modules are internal and may move.
Names are loaded on first use (PEP 562), so ``import tournament`` imports no numpy.
"""

from __future__ import annotations

__version__ = "0.1.0"
"""The package's version: the one place it is written (pyproject reads it from here)."""

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast

_FACE: dict[str, str] = {
    # the strategy interface
    "Decision": "tournament.play.strategy",
    "Observation": "tournament.play.strategy",
    "Strategy": "tournament.play.strategy",
    "Team": "tournament.game.team",
    "Configurable": "tournament.params",
    "Parameter": "tournament.params",
    # arenas
    "Arena": "tournament.game.arena",
    "Rules": "tournament.game.arena",
    "TeamSetup": "tournament.game.arena",
    "load_arena_file": "tournament.game.arena_file",
    # move helpers
    "candidates": "tournament.game.moves",
    "resolve_clashes": "tournament.game.moves",
    "step_to_point": "tournament.game.moves",
    "step_towards": "tournament.game.moves",
    # predictors
    "Operator": "tournament.planning.predictor",
    "PredictionError": "tournament.planning.predictor",
    "Predictor": "tournament.planning.predictor",
    "Situation": "tournament.planning.predictor",
    "cached_operator": "tournament.planning.predictor",
    # lag on the Cornell engine
    "OrdersInFlight": "tournament.planning.lag",
    # playing a match, and its record
    "DEFAULT_TIME_LIMIT": "tournament.choices",
    "play_match": "tournament.play.engines",
    "MatchRecord": "tournament.game.record",
    "Outcome": "tournament.game.record",
    "load_record": "tournament.game.record",
    # plugins and their registries
    "arena_registry": "tournament.plugins.manager",
    "get_plugin_manager": "tournament.plugins.manager",
    "predictor_registry": "tournament.plugins.manager",
    "strategy_registry": "tournament.plugins.manager",
    # errors
    "ArenaError": "tournament.errors",
    "RegistrationError": "tournament.errors",
    "SpecError": "tournament.errors",
    "TournamentError": "tournament.errors",
}
"""Public name -> the internal module that holds it today."""

_MODULES = ("rl", "testing")
"""The documented public submodules, also reachable as attributes."""

__all__ = [
    "DEFAULT_TIME_LIMIT",
    "Arena",
    "ArenaError",
    "Configurable",
    "Decision",
    "MatchRecord",
    "Observation",
    "Operator",
    "OrdersInFlight",
    "Outcome",
    "Parameter",
    "PredictionError",
    "Predictor",
    "RegistrationError",
    "Rules",
    "Situation",
    "SpecError",
    "Strategy",
    "Team",
    "TeamSetup",
    "TournamentError",
    "__version__",
    "arena_registry",
    "cached_operator",
    "candidates",
    "get_plugin_manager",
    "hookimpl",
    "load_arena_file",
    "load_record",
    "play_match",
    "predictor_registry",
    "resolve_clashes",
    "rl",
    "step_to_point",
    "step_towards",
    "strategy_registry",
    "testing",
]


def __getattr__(name: str) -> object:
    """Load a public name from its module on first use, and keep it here (``hookimpl``: the
    marker for hook implementations in a tournament plugin, see
    ``tournament.plugins.hookspecs``)."""
    import importlib

    if name == "hookimpl":
        import pluggy

        value: object = pluggy.HookimplMarker("tournament")
    elif name in _FACE:
        value = getattr(importlib.import_module(_FACE[name]), name)
    elif name in _MODULES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The public names, loaded or not."""
    return sorted({*globals(), *__all__})


if TYPE_CHECKING:  # what type checkers and IDEs see; at run time __getattr__ loads these
    import pluggy

    from tournament import rl, testing
    from tournament.choices import DEFAULT_TIME_LIMIT
    from tournament.errors import ArenaError, RegistrationError, SpecError, TournamentError
    from tournament.game.arena import Arena, Rules, TeamSetup
    from tournament.game.arena_file import load_arena_file
    from tournament.game.moves import candidates, resolve_clashes, step_to_point, step_towards
    from tournament.game.record import MatchRecord, Outcome, load_record
    from tournament.game.team import Team
    from tournament.params import Configurable, Parameter
    from tournament.planning.lag import OrdersInFlight
    from tournament.planning.predictor import (
        Operator,
        PredictionError,
        Predictor,
        Situation,
        cached_operator,
    )
    from tournament.play.engines import play_match
    from tournament.play.strategy import Decision, Observation, Strategy
    from tournament.plugins.manager import (
        arena_registry,
        get_plugin_manager,
        predictor_registry,
        strategy_registry,
    )

    hookimpl: pluggy.HookimplMarker
