"""A plugin class's ``__module__`` is its own word: naming another distribution's module (or
none that exists) must not keep its matches' identity when its code changes."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from tournament.plugins import manager
from tournament.runs import identity

PLUGIN = '''
"""A one-file plugin whose class names a module not its own."""
from tournament import Strategy, hookimpl


class Masked(Strategy):
    """Stays{edit}."""

    name = "masked-probe"

    def step(self, obs):
        return obs.own


Masked.__module__ = {module!r}


@hookimpl
def register_strategies(register):
    register(Masked)
'''


def _code(path: Path, module: str, edit: str, monkeypatch) -> str:
    path.write_text(PLUGIN.format(edit=edit, module=module))
    sys.modules.pop(path.stem, None)
    monkeypatch.setattr(manager, "_pm", None)
    identity._installed_digest.cache_clear()
    identity._sources_digest.cache_clear()
    part = identity.strategy_part(manager.strategy_registry(), "masked-probe", None, "none", 0)
    sys.modules.pop(path.stem, None)
    return part["code"]


@pytest.mark.parametrize("module", ["numpy", "numpy.linalg", "no_such_module_anywhere"])
def test_an_edit_of_a_plugin_whose_class_names_another_module_plays_again(
        module, tmp_path, monkeypatch):
    """An edit of the plugin's file changes its strategy's code version."""
    path = tmp_path / "masked_probe_plugin.py"
    monkeypatch.setenv("TOURNAMENT_PLUGINS", str(path))
    first = _code(path, module, "", monkeypatch)
    edited = _code(path, module, " (edited)", monkeypatch)
    monkeypatch.undo()
    manager._pm = None
    assert edited != first, (first, edited)
