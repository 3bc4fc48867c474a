"""The learning example trains for real (briefly), saves its policy, and the cup plays it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def test_train_then_the_cup_plays_the_saved_policy(tmp_path):
    trained = subprocess.run(
        [sys.executable, "examples/rl/train_cem.py", "--iterations", "3", "--population", "8",
         "--elite", "3", "--seeds", "2", "--out", str(tmp_path / "attacker.npz")],
        capture_output=True, text=True, cwd=ROOT, check=False, timeout=300)
    assert trained.returncode == 0, trained.stderr[-3000:]
    assert "iteration 3:" in trained.stdout
    with np.load(tmp_path / "attacker.npz") as saved:
        assert saved["weights"].shape == (5,) and np.isfinite(saved["weights"]).all()
    cup = (ROOT / "examples" / "rl" / "cup.toml").read_text()
    cup = cup.replace("examples/rl/linear_policy.py", str(ROOT / "examples/rl/linear_policy.py"))
    cup = cup.replace("seeds = 30", "seeds = 2").replace('"small", "thesis-300"', '"small"')
    (tmp_path / "cup.toml").write_text(cup)
    played = subprocess.run(
        [sys.executable, "-m", "tournament.cli", "run", "cup.toml", "--db", "r.sqlite",
         "--jobs", "1", "--json"],
        capture_output=True, text=True, cwd=tmp_path, check=False, timeout=300)
    assert played.returncode == 0, played.stderr[-3000:]
    out = json.loads(played.stdout)
    assert out["played"] == 18 and out["errors"] == out["faults"] == 0
    names = [e["strategy"] for e in out["summary"]["leaderboards"]["attackers"]]
    assert any(n.startswith("policy:") for n in names)
