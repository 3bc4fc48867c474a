"""The registries: a variant's canonical label."""

from __future__ import annotations

import pytest

from tournament.errors import SpecError
from tournament.game.team import Team
from tournament.plugins.manager import strategy_registry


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
