"""The plugin manager: built-in plugins and installed ones (entry-point group ``tournament``)."""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from types import MappingProxyType, ModuleType
from typing import TYPE_CHECKING, Any

import pluggy

from tournament.errors import RegistrationError
from tournament.plugins import hookspecs
from tournament.plugins.registry import (
    DISABLE_AUTOLOAD_ENV,
    ArenaRegistry,
    Entry,
    PredictorRegistry,
    Registry,
    StrategyRegistry,
)
from tournament.text import did_you_mean

if TYPE_CHECKING:
    from tournament.game.arena import Arena

ENTRY_POINT_GROUP = "tournament"

PLUGINS_ENV = "TOURNAMENT_PLUGINS"
"""Comma-separated plugins to register in every process, workers included (like pytest's
PYTEST_PLUGINS): modules on the Python path, or paths to ``.py`` files (the one-file route:
``TOURNAMENT_PLUGINS=hold.py``). How tests and scripts add plugins without installing them."""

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
                module = _import_plugin(name)
            except ImportError as exc:
                raise RegistrationError(f"${PLUGINS_ENV}: cannot import {name!r}: {exc}"
                                        ) from None
            except Exception as exc:  # the module itself failed as it was imported
                raise RegistrationError(f"${PLUGINS_ENV}: importing {name!r} failed: "
                                        f"{type(exc).__name__}: {exc}") from None
            if pm.is_registered(module):  # listed twice, perhaps spelt two ways: once is enough
                continue
            try:
                pm.register(module, name=name)
            except (pluggy.PluginValidationError, ValueError) as exc:
                raise RegistrationError(f"${PLUGINS_ENV}: {exc}") from None
        if not os.environ.get(DISABLE_AUTOLOAD_ENV):
            try:
                pm.load_setuptools_entrypoints(ENTRY_POINT_GROUP)
            except Exception as exc:  # a broken installed plugin: say which, and the way out
                which, named = _failed_entry_point(pm)
                raise RegistrationError(
                    f"{which} failed to load: {type(exc).__name__}: {exc}{_where(exc, named)}"
                    f" (uninstall it, or set {DISABLE_AUTOLOAD_ENV}=1 to run without "
                    "installed plugins)") from None
        _check_hooks(pm)
        _pm = pm
    return _pm


def _failed_entry_point(pm: pluggy.PluginManager) -> tuple[str, str]:
    """The installed plugin whose loading failed, as pluggy loads them (the first entry point
    of the tool's group, in the order of the installed distributions, not registered), and
    its module's name ("" where it is not known)."""
    # here, not at the top: --help stays fast
    import importlib.metadata

    try:
        for dist in importlib.metadata.distributions():
            for ep in dist.entry_points:
                if ep.group == ENTRY_POINT_GROUP and pm.get_plugin(ep.name) is None \
                        and not pm.is_blocked(ep.name):
                    return (f"the installed plugin {ep.name!r} ({ep.value}, installed by "
                            f"{dist.metadata['Name']} {dist.version})", ep.module)
    except Exception:  # a broken install's metadata: the group is all that is known
        pass
    return f"an installed plugin (entry point group {ENTRY_POINT_GROUP!r})", ""


def _where(exc: BaseException, module: str = "") -> str:
    """`` at FILE, line N``: where an exception was raised (a syntax error: where it is), in
    the files of ``module``'s top-level package where the traceback passes through them
    (not in a library it called)."""
    # here, not at the top: --help stays fast
    import traceback

    if isinstance(exc, SyntaxError) and exc.filename:
        return f" at {exc.filename}, line {exc.lineno}"
    frames = traceback.extract_tb(exc.__traceback__)
    try:
        spec = importlib.util.find_spec(module.partition(".")[0]) if module else None
    except (ImportError, ValueError):
        spec = None
    origin = spec.origin if spec and spec.origin else ""
    home = os.path.dirname(origin) if origin.endswith("__init__.py") else origin
    own = [f for f in frames if home and f.filename.startswith(home)] or list(frames)
    return f" at {own[-1].filename}, line {own[-1].lineno}" if own else ""


def _check_hooks(pm: pluggy.PluginManager) -> None:
    """Refuse a plugin that implements a hook the tool has not (a misspelt name would
    otherwise register nothing, silently), or a ``$TOURNAMENT_PLUGINS`` module that
    implements none of the tool's (an installed one may be another tool's: the entry-point
    group's name is a common word)."""
    hooks = [name for name in vars(hookspecs) if name.startswith("register_")]
    installed = {id(plugin): dist for plugin, dist in pm.list_plugin_distinfo()}
    for name, caller in vars(pm.hook).items():
        if isinstance(caller, pluggy.HookCaller) and not caller.has_spec():
            for impl in caller.get_hookimpls():
                if impl.optionalhook:
                    continue
                dist = installed.get(id(impl.plugin))
                way_out = (f" (installed by {dist.project_name}; set {DISABLE_AUTOLOAD_ENV}=1 to "
                           "run without installed plugins)" if dist is not None else "")
                raise RegistrationError(
                    f"plugin {impl.plugin_name!r}: {name!r} is not a hook of the tool"
                    f"{did_you_mean(name, hooks)}; the tool's hooks are {', '.join(hooks)}"
                    f"{way_out}")
    for name, plugin in pm.list_name_plugin():
        if name in DEFAULT_PLUGINS or plugin is None or pm.get_hookcallers(plugin):
            continue
        unmarked = [h for h in hooks if callable(getattr(plugin, h, None))]
        if unmarked or id(plugin) not in installed:  # an installed one may be another tool's
            raise RegistrationError(
                f"plugin {name!r}: implements none of the tool's hooks ({', '.join(hooks)})"
                + (f"; {', '.join(unmarked)} is not marked" if unmarked else "")
                + ": mark each with @tournament.hookimpl")


def _import_plugin(name: str) -> ModuleType:
    """A plugin module of ``$TOURNAMENT_PLUGINS``: a ``.py`` file by its path (imported as a
    module named after the file), else a module on the Python path."""
    if not name.endswith(".py"):
        return importlib.import_module(name)
    path = Path(name).expanduser().resolve()
    if not path.is_file():
        raise ImportError(f"no such file: {path}")
    known = sys.modules.get(path.stem)
    if known is not None:
        if Path(getattr(known, "__file__", "") or "").resolve() == path:
            return known
        raise ImportError(f"a module called {path.stem!r} is imported already (from "
                          f"{getattr(known, '__file__', None) or 'built in'}); rename the file")
    spec = importlib.util.spec_from_file_location(path.stem, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"{path} cannot be imported as a module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module  # so that its classes pickle and worker processes find it
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[path.stem]
        raise
    return module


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
    registry.foreign_parts = _foreign_predictors(predictor_registry(pm))
    return registry


def _foreign_predictors(predictors: PredictorRegistry) -> Mapping[str, Entry]:
    """The predictors plugins registered (not the tool's own), by name."""
    return MappingProxyType({name: predictors.entry(name) for name in predictors.names()
                             if predictors.entry(name).plugin not in DEFAULT_PLUGINS})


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


def shared_strategy_registry() -> StrategyRegistry:
    """``strategy_registry()`` of the process's plugin manager, kept until its plugins
    change (``_shared_registry``)."""
    registry = _shared_registry("register_strategies", StrategyRegistry)
    assert isinstance(registry, StrategyRegistry)
    registry.foreign_parts = _foreign_predictors(shared_predictor_registry())
    return registry


def shared_arena_registry() -> ArenaRegistry:
    """``arena_registry()`` of the process's plugin manager, kept until its plugins change."""
    registry = _shared_registry("register_arenas", ArenaRegistry)
    assert isinstance(registry, ArenaRegistry)
    return registry


def shared_predictor_registry() -> PredictorRegistry:
    """``predictor_registry()`` of the process's plugin manager, kept until its plugins
    change: strategies that make predictors make them every match."""
    registry = _shared_registry("register_predictors", PredictorRegistry)
    assert isinstance(registry, PredictorRegistry)
    return registry


_SHARED: dict[str, tuple[pluggy.PluginManager, list[tuple[str, object]], Registry]] = {}


def _shared_registry(hook_name: str, make: Callable[[], Registry]) -> Registry:
    """One registry per hook for the process, made again when the plugin manager or any of
    its plugins changes (reading the hooks costs a few milliseconds, and a tournament's
    workers look up strategies and predictors every match). Callers look up and create;
    they never register into it."""
    pm = get_plugin_manager()
    plugins = pm.list_name_plugin()
    known = _SHARED.get(hook_name)
    if (known is not None and known[0] is pm and len(known[1]) == len(plugins)
            and all(a == c and b is d for (a, b), (c, d) in zip(known[1], plugins, strict=True))):
        return known[2]
    registry = _collect(hook_name, make(), pm)
    _SHARED[hook_name] = (pm, plugins, registry)
    return registry


_ARENAS: dict[Any, Any] = {}
"""Arenas with rule overrides, made once per shared arena registry."""


def resolve_arena(spec: str, rules: dict[str, Any]) -> Arena:
    """The arena a tournament names (a registered name or a file), with the tournament's
    rule overrides applied; made once while the shared arena registry stands."""
    arenas = shared_arena_registry()
    if _ARENAS.get("registry") is not arenas:
        _ARENAS.clear()
        _ARENAS["registry"] = arenas
    key = (spec, tuple(sorted(rules.items())))
    if key not in _ARENAS:
        arena = arenas.resolve(spec)
        if rules:
            arena = dataclasses.replace(arena, rules=dataclasses.replace(arena.rules, **rules))
        _ARENAS[key] = arena
    return _ARENAS[key]


def plugin_distributions(pm: pluggy.PluginManager | None = None) -> dict[str, str]:
    """Plugin name -> "distribution version" for plugins installed by entry point."""
    pm = pm or get_plugin_manager()
    out = {}
    for plugin, dist in pm.list_plugin_distinfo():
        name = pm.get_name(plugin)
        if name:
            out[name] = f"{dist.project_name} {dist.version}"
    return out
