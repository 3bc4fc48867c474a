"""The example plugin package installs for real and plays through entry-point discovery."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "strategy-plugin"


def test_installed_plugin_is_discovered_and_plays_in_a_tournament(tmp_path):
    target = tmp_path / "site"
    source = tmp_path / "source"  # built there: no build/ folder left in the checkout
    shutil.copytree(EXAMPLE, source, ignore=shutil.ignore_patterns("build", "*.egg-info"))
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
         "--no-build-isolation", "--target", str(target), str(source)],
        capture_output=True, text=True, check=False, timeout=300,
    )
    assert install.returncode == 0, install.stderr[-3000:]
    assert list(target.glob("roboflag_example_plugin-*.dist-info"))
    env = {k: v for k, v in os.environ.items() if k != "TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD"}
    env["PYTHONPATH"] = os.pathsep.join([str(target), str(ROOT)])
    listed = subprocess.run([sys.executable, "-m", "tournament.cli", "strategies", "--json"],
                            capture_output=True, text=True, env=env, check=False, timeout=120)
    assert listed.returncode == 0, listed.stderr
    entry = {s["name"]: s for s in json.loads(listed.stdout)}["zone-guard"]
    assert entry["plugin"] == "example"
    assert entry["distribution"].startswith("roboflag-example-plugin")
    played = subprocess.run(
        [sys.executable, "-m", "tournament.cli", "run", "--defenders", "zone-guard", "stay",
         "--attackers", "drone", "--arenas", "thesis-300", "--seeds", "4", "--jobs", "2",
         "--db", str(tmp_path / "r.sqlite"), "--json"],
        capture_output=True, text=True, env=env, check=False, timeout=300,
    )
    assert played.returncode == 0, played.stderr[-3000:]
    out = json.loads(played.stdout)
    assert out["played"] == 8 and out["errors"] == out["faults"] == 0
    board = out["summary"]["leaderboards"]["defenders"]
    assert board[0]["strategy"] == "zone-guard"  # it beats standing still
    tests = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                            str(EXAMPLE / "tests")], capture_output=True, text=True, env=env,
                           check=False, timeout=300, cwd=tmp_path)
    assert tests.returncode == 0, tests.stdout[-3000:]
