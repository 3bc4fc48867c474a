"""The registries: a variant's canonical label, an arena registered as a resource."""

from __future__ import annotations

from pathlib import Path

import pytest

from tournament.errors import SpecError
from tournament.game.team import Team
from tournament.plugins.manager import strategy_registry

ROOT = Path(__file__).resolve().parents[3]


def test_a_variant_has_one_canonical_label_however_it_is_written():
    registry = strategy_registry()
    assert registry.canonical("drone") == "drone"
    assert registry.canonical("drone:speed=1") == "drone"  # the default, written out
    assert registry.canonical("drone:speed=1.0", Team.ATTACKER) == "drone"
    assert registry.canonical("drone:speed=0.5") == "drone:speed=0.5"
    assert registry.canonical("drone:oracle=true") == "drone:oracle=true"
    assert registry.canonical("drone:oracle=false") == "drone"
    with pytest.raises(SpecError, match=r"oracle must be true or false, not 1"):
        registry.canonical("drone:oracle=1")
    with pytest.raises(SpecError, match="plays attacker, not defender"):
        registry.canonical("drone", Team.DEFENDER)



def test_an_unknown_strategy_for_one_team_lists_that_team_s_strategies():
    """A misspelt defender is offered defenders only: drone, an attacker, is neither hinted
    nor listed."""
    registry = strategy_registry()
    with pytest.raises(SpecError) as refused:
        registry.recipe("greedz", Team.DEFENDER)
    message = str(refused.value)
    assert "unknown strategy 'greedz' (did you mean greedy?)" in message
    assert "; defenders registered: " in message
    assert "assign" in message and "drone" not in message
    with pytest.raises(SpecError, match=r"\(did you mean drone\?\).*; attackers registered: "):
        registry.canonical("dron", Team.ATTACKER)
    with pytest.raises(SpecError, match=r"; registered: .*drone.*greedy"):  # no team: all
        registry.canonical("dron")


class _Resource:
    """A packaged arena file as a plugin may register it (``importlib.resources``), counting
    the calls the tool makes of its methods."""

    def __init__(self, text: object) -> None:
        self.text, self.calls = text, 0

    def read_text(self, encoding: str = "utf-8") -> object:
        self.calls += 1
        return self.text

    def __str__(self) -> str:
        return "pkg/resource-arena.toml"


def test_an_arena_registered_as_a_resource_is_read_once_as_it_is_registered():
    from tournament.errors import RegistrationError
    from tournament.plugins.registry import ArenaRegistry

    registry = ArenaRegistry()
    resource = _Resource((ROOT / "arenas" / "small.toml").read_text())
    registry.registrar("a-plugin")(resource)
    assert resource.calls == 1
    resource.text = "width = 'changed'"  # what it says later is never asked
    arena = registry.get("resource-arena")
    assert arena.width == 9 and registry.get("resource-arena") is arena
    assert resource.calls == 1
    with pytest.raises(RegistrationError, match="gave no text"):
        registry.registrar("a-plugin")(_Resource(b"width = 9"))


def test_a_misspelt_parameter_gets_a_did_you_mean_and_an_unknown_name_the_plugin_hint(
        monkeypatch):
    registry = strategy_registry()
    with pytest.raises(SpecError, match=r"has no parameter 'sped' \(did you mean speed\?\) "
                                        r"\(parameters: speed\)"):
        registry.recipe("drone:sped=2", Team.ATTACKER)
    monkeypatch.delenv("TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    with pytest.raises(SpecError, match=r"unknown strategy 'zzqx' \(a plugin's\? install its "
                                        r"package, whose pyproject\.toml names its module "
                                        r"under \[project\.entry-points\.tournament\], or "
                                        r"name its module or \.py file in TOURNAMENT_PLUGINS\)"):
        registry.recipe("zzqx", Team.ATTACKER)


def test_a_strategy_whose_teams_are_a_property_is_refused_as_it_registers():
    """A strategy's teams are read from its class before any is made: a property there is
    refused with a clear error, not a TypeError at every later spec."""
    from tournament.errors import RegistrationError
    from tournament.play.strategy import Strategy
    from tournament.plugins.registry import StrategyRegistry

    class Shifty(Strategy):
        """Stays."""

        name = "shifty"

        @property
        def teams(self):  # type: ignore[override]
            return (Team.DEFENDER,)

        def step(self, obs):
            return obs.own

    registry = StrategyRegistry()
    with pytest.raises(RegistrationError, match="has teams as a property"):
        registry.registrar("probe-plugin")(Shifty)
    assert "shifty" not in registry
