"""Plugins: registered in-process they show up and play; duplicates are refused."""

from __future__ import annotations

import dataclasses
import json
import sys

import pytest

from tests.conftest import BASE_ARENA
from tournament import Arena, Observation, Strategy, Team, hookimpl
from tournament.cli import main
from tournament.errors import RegistrationError
from tournament.planning.predictor import Predictor
from tournament.plugins import manager as plugins_module
from tournament.plugins.manager import (
    arena_registry,
    get_plugin_manager,
    predictor_registry,
    strategy_registry,
)


class Chaser(Strategy):
    """A test defender that chases attacker 0 (a plugin's strategy)."""

    name = "test-chaser"
    teams = (Team.DEFENDER,)

    def __init__(self, patience: int = 0) -> None:
        self.patience = patience

    def step(self, obs: Observation):
        from tournament.game.moves import resolve_clashes, step_towards

        goal = obs.enemy[[0] * len(obs.own)]
        return resolve_clashes(obs.own, step_towards(self.arena, obs.own, goal, defender=True))


class ChaserPlugin:
    @hookimpl
    def register_strategies(self, register):
        register(Chaser)


@pytest.fixture
def plugin():
    pm = get_plugin_manager()
    pm.register(ChaserPlugin(), name="test-plugin")
    yield "test-plugin"
    pm.unregister(name="test-plugin")


def test_plugin_strategy_is_listed_with_its_plugin(plugin, capsys):
    assert main(["strategies", "--json"]) == 0
    items = {i["name"]: i for i in json.loads(capsys.readouterr().out)}
    assert items["test-chaser"]["plugin"] == "test-plugin"
    assert items["test-chaser"]["teams"] == ["defender"]
    assert items["test-chaser"]["parameters"][0]["name"] == "patience"
    assert items["greedy"]["plugin"] == "tournament.strategies.plugin"


def test_plugin_strategy_plays(plugin, capsys):
    assert main(["play", "small", "test-chaser:patience=2", "drone", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["defender"] == "test-chaser:patience=2" and record["status"] == "normal"


def test_unregistered_plugin_is_gone(plugin):
    get_plugin_manager().unregister(name=plugin)
    try:
        assert "test-chaser" not in strategy_registry()
    finally:
        get_plugin_manager().register(ChaserPlugin(), name=plugin)


def test_shared_registries_are_kept_until_the_plugins_change(plugin):
    from tournament.plugins.manager import shared_strategy_registry

    first = shared_strategy_registry()
    assert shared_strategy_registry() is first and "test-chaser" in first
    pm = get_plugin_manager()
    pm.unregister(name=plugin)
    try:
        assert "test-chaser" not in shared_strategy_registry()
    finally:
        pm.register(ChaserPlugin(), name=plugin)
    again = shared_strategy_registry()
    assert again is not first and "test-chaser" in again


class StillPlugin:
    @hookimpl
    def register_predictors(self, register):
        from tournament.strategies.predictors import Uniform

        class Still(Uniform):
            """A test predictor: the uniform walk under another name."""

            name = "test-still"

        register(Still)


def test_a_plugin_predictor_registered_later_serves_the_lp_planners(thesis):
    from tournament.plugins.manager import shared_predictor_registry

    before = shared_predictor_registry()
    assert "test-still" not in before
    pm = get_plugin_manager()
    pm.register(StillPlugin(), name="test-still-plugin")
    try:
        planner = strategy_registry().create("lp-defense:predictor=test-still")
        assert planner.predictor.name == "test-still"
        assert shared_predictor_registry() is not before
    finally:
        pm.unregister(name="test-still-plugin")
    assert "test-still" not in shared_predictor_registry()


class Duplicate:
    @hookimpl
    def register_strategies(self, register):
        class Other(Strategy):
            name = "greedy"

            def step(self, obs: Observation):
                return obs.own

        register(Other)


def test_duplicate_name_is_refused_naming_both_plugins(capsys):
    pm = get_plugin_manager()
    pm.register(Duplicate(), name="dup-plugin")
    try:
        with pytest.raises(RegistrationError) as info:
            strategy_registry()
        message = str(info.value)
        assert "'greedy' is registered twice" in message
        assert "'tournament.strategies.plugin'" in message and "'dup-plugin'" in message
        assert main(["strategies"]) == 2
        assert "registered twice" in capsys.readouterr().err
    finally:
        pm.unregister(name="dup-plugin")


class NotAStrategy:
    @hookimpl
    def register_strategies(self, register):
        register(object)


class NotAnArena:
    @hookimpl
    def register_arenas(self, register):
        register(object())


class NoTeams:
    @hookimpl
    def register_strategies(self, register):
        class Nobody(Strategy):
            name = "test-nobody"
            teams = ("defender",)  # names, not Team members

            def step(self, obs: Observation):
                return obs.own

        register(Nobody)


class NoFeedback:
    @hookimpl
    def register_predictors(self, register):
        class Blind(Predictor):
            name = "test-blind"

        register(Blind)


class NoStep:
    @hookimpl
    def register_strategies(self, register):
        class Idle(Strategy):
            name = "test-idle"
            teams = (Team.DEFENDER,)

        register(Idle)


@pytest.mark.parametrize(("plugin", "registry", "message"), [
    (NotAStrategy, strategy_registry, r"bad-plugin.*not a Strategy subclass"),
    (NotAnArena, arena_registry, r"bad-plugin.*which is not an arena"),
    (NoTeams, strategy_registry, r"bad-plugin' registered Nobody, which has teams = "
                                 r"\('defender',\): it must name its teams"),
    (NoFeedback, predictor_registry, r"bad-plugin' registered Blind, which defines neither "
                                     r"schedule\(\)"),
    (NoStep, strategy_registry, r"bad-plugin' registered Idle, which defines no step\(obs\)"),
])
def test_registering_what_a_hook_does_not_take_is_refused(plugin, registry, message):
    pm = get_plugin_manager()
    pm.register(plugin(), name="bad-plugin")
    try:
        with pytest.raises(RegistrationError, match=message):
            registry()
    finally:
        pm.unregister(name="bad-plugin")


def test_plugin_arenas_by_path_and_object(tmp_path):
    import tomllib

    from tournament.game.arena_file import arena_from_dict

    path = tmp_path / "mine.toml"
    lines = ["width = 7", "height = 7", "[defense_zone]", "sectors = [[3, 3]]",
             "[defenders]", "count = 1", "start = [[2, 3]]",
             "[attackers]", "count = 1", "start = [[0, 0]]"]
    path.write_text("\n".join(lines))
    assert tomllib.loads(path.read_text())["width"] == 7
    arena = arena_from_dict(BASE_ARENA, source="x", default_name="x")

    class ArenaPlugin:
        @hookimpl
        def register_arenas(self, register):
            register(path)
            register(arena, name="in-memory")

    pm = get_plugin_manager()
    pm.register(ArenaPlugin(), name="arena-plugin")
    try:
        registry = arena_registry()
        assert registry.get("mine").width == 7
        # A plugin's arena is data: the engine plays on a plain copy of its fields, called as
        # it is registered.
        assert registry.get("in-memory") == dataclasses.replace(arena, name="in-memory")
        assert type(registry.get("in-memory")) is Arena
        assert registry.entry("mine").plugin == "arena-plugin"
    finally:
        pm.unregister(name="arena-plugin")


def test_environment_switch_stops_entry_point_loading(monkeypatch):
    calls = []
    monkeypatch.setattr(plugins_module, "_pm", None)
    monkeypatch.setattr("pluggy.PluginManager.load_setuptools_entrypoints",
                        lambda self, group, name=None: calls.append(group) or 0)
    monkeypatch.setenv(plugins_module.DISABLE_AUTOLOAD_ENV, "1")
    plugins_module.get_plugin_manager()
    assert calls == []
    monkeypatch.setattr(plugins_module, "_pm", None)
    monkeypatch.delenv(plugins_module.DISABLE_AUTOLOAD_ENV)
    pm = plugins_module.get_plugin_manager()
    assert calls == ["tournament"]
    assert pm.get_plugin("tournament.strategies.plugin") is not None


def test_an_unknown_name_says_when_installed_plugins_are_switched_off(monkeypatch):
    registry = plugins_module.strategy_registry()
    monkeypatch.setenv(plugins_module.DISABLE_AUTOLOAD_ENV, "1")
    assert ("unknown strategy 'ring' (installed plugins are switched off: "
            "TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD is set); registered: ") in registry.unknown("ring")
    monkeypatch.delenv(plugins_module.DISABLE_AUTOLOAD_ENV)
    assert "switched off" not in registry.unknown("ring")


def test_every_builtin_parameter_is_documented():
    from tournament.plugins.manager import predictor_registry, strategy_registry
    from tournament.strategies.plugin import BUILTIN
    from tournament.strategies.predictors import BUILTIN_PREDICTORS

    assert strategy_registry() and predictor_registry()
    missing = [f"{cls.name}.{p.name}" for cls in (*BUILTIN, *BUILTIN_PREDICTORS)
               for p in cls.parameters() if not p.doc.strip()]
    assert missing == []


@pytest.mark.parametrize(("source", "message"), [
    ("raise RuntimeError('boom')", r"importing 'broken_plugin' failed: RuntimeError: boom"),
    ("from tournament import hookimpl\n\n@hookimpl\ndef register_strategies(registry):\n"
     "    pass\n", r"Plugin 'broken_plugin' for hook 'register_strategies'"),
])
def test_a_broken_plugin_module_is_named_not_a_traceback(source, message, tmp_path,
                                                         monkeypatch):
    (tmp_path / "broken_plugin.py").write_text(source)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(plugins_module, "_pm", None)
    monkeypatch.setenv(plugins_module.PLUGINS_ENV, "broken_plugin")
    with pytest.raises(RegistrationError, match=r"\$TOURNAMENT_PLUGINS: " + message):
        plugins_module.get_plugin_manager()


def test_a_broken_installed_plugin_names_the_way_out(monkeypatch):
    def load(self, group, name=None):
        raise ImportError("No module named 'gone'")

    monkeypatch.setattr(plugins_module, "_pm", None)
    monkeypatch.setattr("pluggy.PluginManager.load_setuptools_entrypoints", load)
    monkeypatch.delenv(plugins_module.DISABLE_AUTOLOAD_ENV, raising=False)
    with pytest.raises(RegistrationError, match=r"installed plugin .* No module named 'gone'"
                                                r".*set TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD=1"):
        plugins_module.get_plugin_manager()


@pytest.mark.parametrize(("source", "raised"), [
    ("x = 1 / 0\n", "ZeroDivisionError: division by zero at {file}, line 1"),
    ("def broken(:\n", "SyntaxError: .* at {file}, line 1")])
def test_a_broken_installed_plugin_is_named_by_entry_point_distribution_and_line(
        source, raised, tmp_path, monkeypatch):
    _install(tmp_path, monkeypatch, "crashing", "crashing_installed", source)
    file = tmp_path / "crashing_installed.py"
    with pytest.raises(RegistrationError) as caught:
        plugins_module.get_plugin_manager()
    message = str(caught.value)
    assert message.startswith("the installed plugin 'crashing' (crashing_installed, installed "
                              "by crashing-dist 1.0) failed to load: "), message
    import re

    assert re.search(raised.format(file=re.escape(str(file))), message), message
    assert message.endswith("(uninstall it, or set TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD=1 to run "
                            "without installed plugins)")
    monkeypatch.setattr(plugins_module, "_pm", None)


def test_a_plugin_file_is_named_by_its_path(tmp_path, monkeypatch):
    (tmp_path / "one_file_plugin.py").write_text(
        "from tournament import Strategy, Team, hookimpl\n\n"
        "class Still(Strategy):\n    '''Stays.'''\n    name = 'one-file-still'\n"
        "    teams = (Team.DEFENDER,)\n    def step(self, obs):\n        return obs.own\n\n"
        "@hookimpl\ndef register_strategies(register):\n    register(Still)\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(plugins_module, "_pm", None)
    monkeypatch.delitem(sys.modules, "one_file_plugin", raising=False)
    monkeypatch.setenv(plugins_module.PLUGINS_ENV, "one_file_plugin.py")
    entry = plugins_module.strategy_registry().entry("one-file-still")
    assert entry.plugin == "one_file_plugin.py"
    monkeypatch.setattr(plugins_module, "_pm", None)
    monkeypatch.setenv(plugins_module.PLUGINS_ENV, "missing.py")
    with pytest.raises(RegistrationError, match=r"cannot import 'missing.py': no such file: "):
        plugins_module.get_plugin_manager()
    monkeypatch.setattr(plugins_module, "_pm", None)


def test_a_plugin_listed_twice_is_registered_once(tmp_path, monkeypatch):
    (tmp_path / "twice_plugin.py").write_text(
        "from tournament import Strategy, Team, hookimpl\n\n"
        "class Still(Strategy):\n    '''Stays.'''\n    name = 'twice-still'\n"
        "    teams = (Team.DEFENDER,)\n    def step(self, obs):\n        return obs.own\n\n"
        "@hookimpl\ndef register_strategies(register):\n    register(Still)\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delitem(sys.modules, "twice_plugin", raising=False)
    for listed in ("twice_plugin.py,twice_plugin.py", f"twice_plugin.py,{tmp_path}/twice_plugin.py",
                   "twice_plugin.py, ./twice_plugin.py"):
        monkeypatch.setattr(plugins_module, "_pm", None)
        monkeypatch.setenv(plugins_module.PLUGINS_ENV, listed)
        entry = plugins_module.strategy_registry().entry("twice-still")
        assert entry.plugin == "twice_plugin.py"
    monkeypatch.setattr(plugins_module, "_pm", None)


@pytest.mark.parametrize(("source", "expected"), [
    ("from tournament import hookimpl\n\n@hookimpl\ndef register_strategys(register):\n"
     "    pass\n",
     "'register_strategys' is not a hook of the tool (did you mean register_strategies?); "
     "the tool's hooks are register_strategies, register_arenas, register_predictors"),
    ("def register_strategies(register):\n    pass\n",
     "implements none of the tool's hooks (register_strategies, register_arenas, "
     "register_predictors); register_strategies is not marked: mark each with "
     "@tournament.hookimpl"),
])
def test_a_plugin_that_would_register_nothing_is_refused(tmp_path, monkeypatch, source,
                                                         expected):
    (tmp_path / "silent_plugin.py").write_text(source)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delitem(sys.modules, "silent_plugin", raising=False)
    monkeypatch.setattr(plugins_module, "_pm", None)
    monkeypatch.setenv(plugins_module.PLUGINS_ENV, "silent_plugin.py")
    with pytest.raises(RegistrationError) as caught:
        plugins_module.strategy_registry()
    assert str(caught.value) == f"plugin 'silent_plugin.py': {expected}"
    monkeypatch.setattr(plugins_module, "_pm", None)


def _install(tmp_path, monkeypatch, entry: str, module: str, source: str) -> None:
    """Plugin module ``module`` on the path, installed (a dist-info) as distribution
    ``ENTRY-dist`` with entry point ``entry``; the plugin manager to be made anew, with
    installed plugins loaded."""
    (tmp_path / f"{module}.py").write_text(source)
    info = tmp_path / f"{entry}_dist-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {entry}-dist\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(f"[tournament]\n{entry} = {module}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, module, raising=False)
    monkeypatch.delenv(plugins_module.DISABLE_AUTOLOAD_ENV)
    monkeypatch.setattr(plugins_module, "_pm", None)


def test_an_installed_plugin_with_a_misspelt_hook_is_named_with_the_way_out(tmp_path,
                                                                             monkeypatch):
    _install(tmp_path, monkeypatch, "misspelt", "misspelt_installed",
             "from tournament import hookimpl\n\n@hookimpl\ndef register_arena(register):\n"
             "    pass\n")
    with pytest.raises(RegistrationError) as caught:
        plugins_module.get_plugin_manager()
    assert str(caught.value) == (
        "plugin 'misspelt': 'register_arena' is not a hook of the tool (did you mean "
        "register_arenas?); the tool's hooks are register_strategies, register_arenas, "
        "register_predictors (installed by misspelt-dist; set "
        "TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD=1 to run without installed plugins)")
    monkeypatch.setattr(plugins_module, "_pm", None)


def test_an_installed_plugin_with_an_unmarked_hook_is_refused(tmp_path, monkeypatch):
    _install(tmp_path, monkeypatch, "unmarked", "unmarked_installed",
             "def register_strategies(register):\n    pass\n")
    with pytest.raises(RegistrationError, match=r"plugin 'unmarked': implements none of the "
                       r"tool's hooks .*; register_strategies is not marked"):
        plugins_module.get_plugin_manager()
    monkeypatch.setattr(plugins_module, "_pm", None)
