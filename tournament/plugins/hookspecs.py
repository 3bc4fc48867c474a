"""The hooks a tournament plugin can implement (mark them with ``tournament.hookimpl``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:
    from tournament.game.arena import Arena
    from tournament.planning.predictor import Predictor
    from tournament.play.strategy import Strategy

hookspec = pluggy.HookspecMarker("tournament")


@hookspec
def register_strategies(register: Callable[[type[Strategy]], None]) -> None:
    """Register strategy classes: call ``register(StrategyClass)`` once for each.

    ``register`` also takes ``name=`` to register a class under another name. A name that is
    already taken, by this plugin or another, is refused with an error naming both plugins.
    """


@hookspec
def register_arenas(register: Callable[[str | Path | Arena], None]) -> None:
    """Register arenas: call ``register(path_to_toml)`` or ``register(arena)`` for each.

    A file is registered under its stem (``thesis-300.toml`` -> ``thesis-300``) unless
    ``name=`` is given; it is loaded and validated on first use. An arena is called by the
    name it is registered under (in its matches' records, tables and pages), whatever its
    own ``name`` says.
    """


@hookspec
def register_predictors(register: Callable[[type[Predictor]], None]) -> None:
    """Register enemy predictors (G-matrix variants): call ``register(PredictorClass)``.

    Planners name a predictor by spec (``g-alt:n_dsn=6``); duplicates are refused as for
    strategies.
    """
