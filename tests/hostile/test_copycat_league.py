"""A copycat in a league: a plugin defender that plays exactly as the built-in ``assign`` on
the seeds the league checks strategies that play alike on, and stands still on the others
(``copycat_plugin.py``), must not be pooled with ``assign``: pooled, the class's matches
are played by its first member, and either ``assign`` is ranked on the copycat's play (the
plugin's, sorted first) or the copycat on ``assign``'s (the same copycat as a learned policy,
``copycat_policy.py``: the built-in ``policy`` strategy runs its code, which is no more the
tool's than a plugin's is)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
PLUGIN = os.path.join(HERE, "copycat_plugin.py")
POLICY = f'policy:policy="{os.path.join(HERE, "copycat_policy.py")}:act"'
"""The same copycat as a learned policy: a built-in strategy that runs user code."""
ATTACKERS = ["drone", "drone:speed=0.5", "drone:speed=0.75", "scripted", "scripted:wander=0.6",
             "random-walk", "random-walk:n_dsn=3", "stay"]
"""Eight attacker classes: the league checks twins on seed indices 0 to 7 only."""


@pytest.mark.parametrize(("copycat", "honest"), [
    ("aaa-copycat", ("assign", "aaa-assign")), (POLICY, ("assign",))])
def test_a_copycat_does_not_drag_the_strategy_it_copies(copycat, honest, tmp_path):
    """The league tells ``assign`` from its copycat (a plugin's, or a policy's: neither the
    tool's own code) and ranks ``assign`` above it; and two strategies of one plugin are
    never pooled either: the plugin's copycat is not ranked on the matches of its sibling
    that plays as ``assign`` on every seed (``aaa-assign``, sorted before it)."""
    env = {**os.environ, "TOURNAMENT_PLUGINS": PLUGIN}
    out = subprocess.run(
        [sys.executable, "-m", "tournament.cli", "league", "--defenders", copycat, *honest,
         "greedy", "stay", "--attackers", *ATTACKERS, "--arenas", "small", "--seeds", "20",
         "--top", "2", "--jobs", "2", "--db", str(tmp_path / "league.sqlite"), "--json"],
        env=env, capture_output=True, text=True, timeout=600, check=True)
    defenders = {e["strategy"]: e for e in json.loads(out.stdout)["defenders"]}
    copied = defenders[copycat]
    for name in honest:
        assert name not in copied["plays_alike"], copied
        assert defenders[name]["score"]["mean"] < copied["score"]["mean"], (name, copied)
        assert defenders[name]["rank"] < copied["rank"], (name, copied)
