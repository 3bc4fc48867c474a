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


@pytest.mark.parametrize("module", [tournament, tournament.rl])
def test_type_checkers_see_what_run_time_loads(module):
    """The TYPE_CHECKING block imports each public name from the module __getattr__ loads it
    from, and __all__ lists exactly the public names."""
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(module))
    (block,) = [n for n in tree.body if isinstance(n, ast.If)
                and getattr(n.test, "id", None) == "TYPE_CHECKING"]
    seen = {alias.name: node.module for node in ast.walk(block)
            if isinstance(node, ast.ImportFrom) for alias in node.names}
    face = module._FACE
    assert {k: v for k, v in seen.items() if k in face} == face
    modules = set(getattr(module, "_MODULES", ()))
    assert set(seen) == set(face) | modules
    eager = {n for n in module.__all__ if n not in face and n not in modules}
    assert all(n in vars(module) for n in eager)
