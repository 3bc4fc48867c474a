"""The plugin manager: built-in plugins and installed ones (entry-point group ``tournament``)."""

from __future__ import annotations

import importlib
import os

import pluggy

from tournament import hookspecs
from tournament.errors import RegistrationError
from tournament.registry import ArenaRegistry, PredictorRegistry, Registry, StrategyRegistry

ENTRY_POINT_GROUP = "tournament"
DISABLE_AUTOLOAD_ENV = "TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD"
"""Set to a non-empty value to skip plugins installed by entry point (the tests do)."""

PLUGINS_ENV = "TOURNAMENT_PLUGINS"
"""Comma-separated modules to register as plugins in every process, workers included (like
pytest's PYTEST_PLUGINS): how tests and scripts add plugins without installing them."""

DEFAULT_PLUGINS = ("tournament.strategies.plugin", "tournament.arenas")

_pm: pluggy.PluginManager | None = None


def get_plugin_manager() -> pluggy.PluginManager:
    """The process-wide plugin manager, created with the built-ins on first use."""
    global _pm
    if _pm is None:
        pm = pluggy.PluginManager(ENTRY_POINT_GROUP)
        pm.add_hookspecs(hookspecs)
        for name in DEFAULT_PLUGINS:
            pm.register(importlib.import_module(name), name=name)
        for name in filter(None, (m.strip() for m in os.environ.get(PLUGINS_ENV, "").split(","))):
            try:
                module = importlib.import_module(name)
            except ImportError as exc:
                raise RegistrationError(f"${PLUGINS_ENV}: cannot import {name!r}: {exc}"
                                        ) from None
            except Exception as exc:  # the module itself failed as it was imported
                raise RegistrationError(f"${PLUGINS_ENV}: importing {name!r} failed: "
                                        f"{type(exc).__name__}: {exc}") from None
            try:
                pm.register(module, name=name)
            except pluggy.PluginValidationError as exc:
                raise RegistrationError(f"${PLUGINS_ENV}: {exc}") from None
        if not os.environ.get(DISABLE_AUTOLOAD_ENV):
            try:
                pm.load_setuptools_entrypoints(ENTRY_POINT_GROUP)
            except Exception as exc:  # a broken installed plugin: say which, and the way out
                raise RegistrationError(
                    f"an installed plugin (entry point group {ENTRY_POINT_GROUP!r}) failed to "
                    f"load: {type(exc).__name__}: {exc} (set {DISABLE_AUTOLOAD_ENV}=1 to run "
                    "without installed plugins)") from None
        _pm = pm
    return _pm


def _collect(hook_name: str, registry: Registry, pm: pluggy.PluginManager | None) -> Registry:
    pm = pm or get_plugin_manager()
    hook = getattr(pm.hook, hook_name)
    # Each implementation gets a register bound to its plugin's name, so a duplicate names both.
    # pluggy calls implementations last-registered first; keep its order.
    for impl in reversed(hook.get_hookimpls()):
        try:
            impl.function(register=registry.registrar(impl.plugin_name))
        except RegistrationError:
            raise
        except Exception as exc:
            raise RegistrationError(
                f"plugin {impl.plugin_name!r} failed in {hook_name}: {type(exc).__name__}: {exc}"
            ) from exc
    return registry


def strategy_registry(pm: pluggy.PluginManager | None = None) -> StrategyRegistry:
    """Every registered strategy, from built-ins and plugins."""
    registry = _collect("register_strategies", StrategyRegistry(), pm)
    assert isinstance(registry, StrategyRegistry)
    return registry


def arena_registry(pm: pluggy.PluginManager | None = None) -> ArenaRegistry:
    """Every registered arena, from built-ins and plugins."""
    registry = _collect("register_arenas", ArenaRegistry(), pm)
    assert isinstance(registry, ArenaRegistry)
    return registry


def predictor_registry(pm: pluggy.PluginManager | None = None) -> PredictorRegistry:
    """Every registered enemy predictor, from built-ins and plugins."""
    registry = _collect("register_predictors", PredictorRegistry(), pm)
    assert isinstance(registry, PredictorRegistry)
    return registry


def plugin_distributions(pm: pluggy.PluginManager | None = None) -> dict[str, str]:
    """Plugin name -> "distribution version" for plugins installed by entry point."""
    pm = pm or get_plugin_manager()
    out = {}
    for plugin, dist in pm.list_plugin_distinfo():
        name = pm.get_name(plugin)
        if name:
            out[name] = f"{dist.project_name} {dist.version}"
    return out
