"""RoboFlag strategy tournaments: arenas, a game engine and strategy plugins."""

from __future__ import annotations

__version__ = "0.1.0"

# The public names are imported on first use (PEP 562), so that ``import tournament`` (and the
# command line's --help and --version) does not pay for numpy, scipy and pluggy.
_LAZY = {
    "Arena": "tournament.arena", "Rules": "tournament.arena", "TeamSetup": "tournament.arena",
    "ArenaError": "tournament.errors", "SpecError": "tournament.errors",
    "TournamentError": "tournament.errors",
    "Configurable": "tournament.params", "Parameter": "tournament.params",
    "Decision": "tournament.strategy", "Observation": "tournament.strategy",
    "Strategy": "tournament.strategy", "Team": "tournament.strategy",
}

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any

    import pluggy

    from tournament.arena import Arena, Rules, TeamSetup
    from tournament.errors import ArenaError, SpecError, TournamentError
    from tournament.params import Configurable, Parameter
    from tournament.strategy import Decision, Observation, Strategy, Team

    hookimpl: pluggy.HookimplMarker


def __getattr__(name: str) -> Any:
    """The public names, imported when first asked for."""
    if name == "hookimpl":
        import pluggy

        # The marker for hook implementations in a tournament plugin (``tournament.hookspecs``).
        value: Any = pluggy.HookimplMarker("tournament")
    elif name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
    else:
        raise AttributeError(f"module 'tournament' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the lazily imported ones included."""
    return sorted({*globals(), *__all__})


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
