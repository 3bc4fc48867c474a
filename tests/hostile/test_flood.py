"""A strategy that never takes what the engine sends it (it floods the oracle and reads no
answer) fills its socket's buffer: the engine's send must time out as the strategy's fault,
scored, not stall the match until its worker is killed at the match's timeout (660 s here) and
the match stored as the tool's error, which no table scores."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tournament.play.sandbox import protections

HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.mark.skipif(protections().level != "sandbox",
                    reason="needs bubblewrap (.ci/run installs it)")
def test_a_strategy_that_reads_no_answer_times_out_as_its_own_fault(tmp_path):
    env = {**os.environ, "TOURNAMENT_PLUGINS": os.path.join(HERE, "flood_plugin.py")}
    db = tmp_path / "flood.sqlite"
    out = subprocess.run(
        [sys.executable, "-m", "tournament.cli", "run", "--defenders", "flood:oracle=true",
         "--attackers", "drone", "--arenas", "small", "--seeds", "1", "--jobs", "1",
         "--time-limit", "0.5", "--db", str(db), "--json"],
        env=env, capture_output=True, text=True, timeout=240, check=True)
    result = json.loads(out.stdout)
    assert (result["played"], result["faults"], result["errors"]) == (1, 1, 0)
    out = subprocess.run([sys.executable, "-m", "tournament.cli", "matches", "--db", str(db),
                          "--json"], env=env, capture_output=True, text=True, check=True)
    (match,) = json.loads(out.stdout)["matches"]
    assert (match["status"], match["at_fault"]) == ("timeout", "defender")
