"""Registers the built-in strategies and predictors through the plugin hooks."""

from __future__ import annotations

from collections.abc import Callable

from tournament import hookimpl

from .baseline import Assignment, Greedy, Stay
from .distributed import DistributedDefense
from .lp import LPAttack, LPDefense
from .policy import PolicyStrategy
from .predictors import BUILTIN_PREDICTORS
from .pursuit import Pursuit
from .scripted import Drone, RandomWalk, ScriptedPath

BUILTIN = (Stay, Greedy, Assignment, Pursuit, ScriptedPath, Drone, RandomWalk, LPDefense,
           LPAttack, DistributedDefense, PolicyStrategy)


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
