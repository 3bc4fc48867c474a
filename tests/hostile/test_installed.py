"""The hostile plugin installed as a real distribution, found by its entry point, in a run
of the command line: its tricks change nothing of the honest matches, the scores or the
database, and leave no process behind."""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from tournament.play.sandbox import protections
from tournament.runs.runner import comparable
from tournament.runs.store import Store

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "tests" / "hostile" / "package"

pytestmark = pytest.mark.skipif(protections().level != "sandbox",
                                reason="needs bubblewrap (.ci/run installs it)")


def _cli(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "tournament.cli", *args], capture_output=True,
                          text=True, env=env, check=False, timeout=300)


def test_an_installed_hostile_plugin_changes_nothing_it_should_not(tmp_path):
    target, source = tmp_path / "site", tmp_path / "source"
    shutil.copytree(PACKAGE, source, ignore=shutil.ignore_patterns("build", "*.egg-info"))
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
         "--no-build-isolation", "--target", str(target), str(source)],
        capture_output=True, text=True, check=False, timeout=300)
    assert install.returncode == 0, install.stderr[-3000:]
    env = {k: v for k, v in os.environ.items()
           if k not in ("TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD", "TOURNAMENT_PLUGINS")}
    env["PYTHONPATH"] = os.pathsep.join([str(target), str(ROOT)])
    listed = json.loads(_cli(env, "strategies", "--json").stdout)
    found = {s["name"]: s for s in listed}
    assert found["hostile-killer"]["distribution"].startswith("roboflag-hostile")

    marker = f"roboflag-installed-hostile-{os.getpid()}"
    db = tmp_path / "r.sqlite"
    played = _cli(env, "run", "--defenders", "greedy", "hostile-quitter", "hostile-liar",
                  "--attackers", "drone", "hostile-killer", f"hostile-breeder:marker={marker}",
                  "--arenas", "small", "--seeds", "2", "--jobs", "2", "--db", str(db),
                  "--name", "hostile", "--json")
    assert played.returncode == 0, played.stderr[-3000:]
    out = json.loads(played.stdout)  # one strict JSON document: nothing a strategy printed
    assert out["played"] == 18 and out["run"]["finished"]
    board = [row["strategy"] for row in out["summary"]["leaderboards"]["defenders"]]
    assert board[0] == "greedy"  # the faulting defenders are scored by the forfeit rule
    left = subprocess.run(["pgrep", "-f", marker], capture_output=True, text=True, check=False)
    assert left.stdout.strip() == ""
    assert sqlite3.connect(db).execute("PRAGMA integrity_check").fetchone() == ("ok",)

    fresh_db = tmp_path / "fresh.sqlite"
    fresh = _cli(env, "run", "--defenders", "greedy", "--attackers", "drone", "--arenas",
                 "small", "--seeds", "2", "--db", str(fresh_db), "--name", "fresh", "--json")
    assert fresh.returncode == 0, fresh.stderr[-3000:]
    with Store(db) as store, Store(fresh_db) as clean:
        ours = [comparable(r) for r in store.matches(store.run("hostile").id)
                if r["defender"] == "greedy" and r["attacker"] == "drone"]
        theirs = [comparable(r) for r in clean.matches(clean.run("fresh").id)]
        rows = list(store.matches(store.run("hostile").id))
    assert ours == theirs and len(ours) == 2
    for row in rows:
        if row["defender"] in ("hostile-quitter", "hostile-liar") and row["status"] != "normal":
            assert row["at_fault"] == "defender"
