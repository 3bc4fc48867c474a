"""The public face: every public name loads from ``tournament``, and importing it stays light."""

from __future__ import annotations

import subprocess
import sys

import pytest

import tournament
import tournament.rl


def test_import_tournament_imports_no_numpy():
    code = ("import sys, tournament; heavy = {'numpy', 'scipy', 'rich', 'matplotlib'} & "
            "set(sys.modules); print(sorted(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("module", [tournament, tournament.rl])
def test_every_public_name_loads_and_is_listed(module):
    for name in module.__all__:
        assert getattr(module, name) is not None, name
    assert set(module.__all__) <= set(dir(module))
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        module.no_such_name  # noqa: B018


def test_the_face_lists_what_plugin_authors_need():
    needed = {"Strategy", "Team", "Observation", "Decision", "Arena", "hookimpl", "play_match",
              "strategy_registry", "arena_registry", "predictor_registry", "Predictor",
              "resolve_clashes", "step_towards", "candidates", "step_to_point", "testing", "rl",
              "MatchRecord", "OrdersInFlight", "__version__"}
    assert needed <= set(tournament.__all__)


def test_play_match_takes_names_and_specs():
    record = tournament.play_match("small", "greedy", "drone:speed=0.5", seed=1)
    assert record.status == "normal" and record.attacker == "drone:speed=0.5"
    assert record.defender_positions[0] != record.defender_positions[-1]


def test_the_rl_module_names_the_extra_to_install():
    assert tournament.rl.EXTRA_HINT == "pip install 'roboflag-tournament[rl]'"
    code = ("import sys; sys.modules['gymnasium'] = None\n"
            "try:\n    import tournament.rl.env\n"
            "except ImportError as exc:\n    print(exc)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60).stdout
    assert "pip install 'roboflag-tournament[rl]'" in out
