"""Registers the built-in strategies and predictors through the plugin hooks."""

from __future__ import annotations

from collections.abc import Callable

from strategies.baseline import Assignment, Greedy, Stay
from strategies.lp import LPAttack, LPDefense
from strategies.predictors import BUILTIN_PREDICTORS
from strategies.scripted import Drone, RandomWalk, ScriptedPath
from tournament import hookimpl

BUILTIN = (Stay, Greedy, Assignment, ScriptedPath, Drone, RandomWalk, LPDefense, LPAttack)


@hookimpl
def register_strategies(register: Callable[..., None]) -> None:
    """Register every built-in strategy class."""
    for cls in BUILTIN:
        register(cls)


@hookimpl
def register_predictors(register: Callable[..., None]) -> None:
    """Register every built-in enemy predictor class."""
    for cls in BUILTIN_PREDICTORS:
        register(cls)
