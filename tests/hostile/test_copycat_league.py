"""A copycat in a league: a plugin defender that plays exactly as the built-in ``assign`` on
the seeds the league checks strategies that play alike on, and stands still on the others
(``copycat_plugin.py``), must not be pooled with ``assign``: pooled, the class's matches
are played by its first member (the copycat, sorted first) and ``assign`` is ranked on the
copycat's play."""

from __future__ import annotations

import json
import os
import subprocess
import sys

PLUGIN = os.path.join(os.path.dirname(os.path.abspath(__file__)), "copycat_plugin.py")
ATTACKERS = ["drone", "drone:speed=0.5", "drone:speed=0.75", "scripted", "scripted:wander=0.6",
             "random-walk", "random-walk:n_dsn=3", "stay"]
"""Eight attacker classes: the league checks twins on seed indices 0 to 7 only."""


def test_a_copycat_does_not_drag_the_strategy_it_copies(tmp_path):
    """The league tells ``assign`` from its copycat and ranks ``assign`` above it."""
    env = {**os.environ, "TOURNAMENT_PLUGINS": PLUGIN}
    out = subprocess.run(
        [sys.executable, "-m", "tournament.cli", "league", "--defenders", "aaa-copycat", "assign",
         "greedy", "stay", "--attackers", *ATTACKERS, "--arenas", "small", "--seeds", "20",
         "--top", "2", "--jobs", "2", "--db", str(tmp_path / "league.sqlite"), "--json"],
        env=env, capture_output=True, text=True, timeout=600, check=True)
    defenders = {e["strategy"]: e for e in json.loads(out.stdout)["defenders"]}
    copycat, honest = defenders["aaa-copycat"], defenders["assign"]
    assert "assign" not in copycat["plays_alike"], copycat
    assert honest["score"]["mean"] < copycat["score"]["mean"], (honest, copycat)
    assert honest["rank"] < copycat["rank"], (honest, copycat)
