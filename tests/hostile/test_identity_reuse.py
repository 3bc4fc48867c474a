"""Reuse by identity against a plugin's code: every file of a plugin's that plays in a match
counts in its identity, so that an edit plays its matches again rather than reusing the old
ones (a predictor a built-in planner names, a policy's code, a plugin package's other
modules)."""

from __future__ import annotations

import sys
from collections.abc import Callable

import pytest

from tournament.game.team import Team
from tournament.plugins import manager
from tournament.runs import identity

PREDICTOR = '''
"""A one-file plugin of a predictor."""
from tournament.strategies.predictors import GDefense
from tournament import hookimpl


class Probe(GDefense):
    """Predicts as g-defense{edit}."""

    name = "probe-pred"


@hookimpl
def register_predictors(register):
    register(Probe)
'''

PACKAGE_PLUGIN = '''
"""A plugin module of a package on the path, whose strategy's moves come from a sibling."""
from tournament import Strategy, Team, hookimpl

from probe_pkg import helper


class Probe(Strategy):
    """Moves as its helper says."""

    name = "probe-pkg"
    teams = (Team.DEFENDER,)

    def step(self, obs):
        return helper.move(obs)


@hookimpl
def register_strategies(register):
    register(Probe)
'''

POLICY = '''
import numpy as np


def act(observations, masks):
    """Stay{edit}."""
    return np.zeros(len(observations), dtype=np.int64)
'''


@pytest.fixture
def fresh(monkeypatch):
    """A part of a strategy's identity as the plugins are now (their modules imported
    again, no digest kept)."""
    def part(spec: str, team: Team = Team.DEFENDER) -> dict:
        for name in [m for m in sys.modules if m.startswith(("probe_", "probe-"))]:
            sys.modules.pop(name)
        monkeypatch.setattr(manager, "_pm", None)
        for cached in (identity._installed_digest, identity._sources_digest,
                       identity._distributions, identity._code_digest):
            cached.cache_clear()
        return identity.strategy_part(manager.strategy_registry(), spec, team, "auto", 2048)

    yield part
    monkeypatch.undo()
    manager._pm = None


def _edited(write: Callable[[str], None], part: Callable[[], dict]) -> tuple[dict, dict]:
    write("")
    first = part()
    write(" (edited)")
    return first, part()


@pytest.mark.parametrize("spec", [
    "lp-defense:predictor=probe-pred",
    'lp-defense:predictor="g-combined:first=g-defense,second=probe-pred"'])
def test_an_edit_of_a_plugin_predictor_replays_the_built_in_planner_naming_it(
        spec, fresh, tmp_path, monkeypatch):
    """The built-in planner's identity holds the code of the plugin predictor it names."""
    path = tmp_path / "probe_pred_plugin.py"
    monkeypatch.setenv("TOURNAMENT_PLUGINS", str(path))
    first, edited = _edited(lambda edit: path.write_text(PREDICTOR.format(edit=edit)),
                            lambda: fresh(spec))
    assert first != edited, first


def test_an_edit_of_a_plugin_packages_other_module_replays_its_matches(
        fresh, tmp_path, monkeypatch):
    """A plugin module of a package on the path (not installed): an edit of a module it
    imports plays its matches again."""
    package = tmp_path / "probe_pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "plugin.py").write_text(PACKAGE_PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("TOURNAMENT_PLUGINS", "probe_pkg.plugin")
    helper = package / "helper.py"
    first, edited = _edited(lambda edit: helper.write_text(
        f"def move(obs):\n    return obs.own  # stays{edit}\n"), lambda: fresh("probe-pkg"))
    assert first != edited, first


@pytest.mark.parametrize("where", ["file", "module"])
def test_an_edit_of_a_policys_code_replays_its_matches(where, fresh, tmp_path, monkeypatch):
    """``policy:policy=FILE.py:act`` and ``policy=MODULE:act`` (a module on the path, not
    installed): the policy's code is in the identity, as its weights are."""
    if where == "file":
        code, spec = tmp_path / "probe_policy.py", f"policy:policy={tmp_path}/probe_policy.py:act"
    else:
        (tmp_path / "probe_policies").mkdir()
        (tmp_path / "probe_policies" / "__init__.py").write_text("")
        code = tmp_path / "probe_policies" / "stay.py"
        spec = "policy:policy=probe_policies.stay:act"
        monkeypatch.syspath_prepend(str(tmp_path))
    first, edited = _edited(lambda edit: code.write_text(POLICY.format(edit=edit)),
                            lambda: fresh(spec))
    assert first != edited, first
