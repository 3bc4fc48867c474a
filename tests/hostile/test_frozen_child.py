"""A child frozen between its calls when the tool's process ends: it must die with it."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tournament.play import cgroups
from tournament.play.sandbox import protections

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGE = os.path.join(ROOT, "tests", "hostile", "package")

# The match plays in a thread; the program ends while the ponderer is frozen between its
# calls (the enemy sleeping 0.5 s a step), as a program that never closes an environment's
# sandboxed opponent does: its atexit closes the sandbox's template.
PROGRAM = """
import glob, os, threading, time
from tournament.game.team import Team
from tournament.play.simple import play_match
from tournament.plugins.manager import shared_arena_registry, shared_strategy_registry

registry = shared_strategy_registry()
threading.Thread(daemon=True, target=lambda: play_match(
    shared_arena_registry().resolve("walls-300"),
    registry.recipe("test-dawdler:seconds=0.5", Team.DEFENDER),
    registry.recipe("hostile-ponderer", Team.ATTACKER), 3, isolation="auto")).start()
mine = f"/sys/fs/cgroup/freezer/roboflag-{os.getpid()}-*/child-*/freezer.state"
for _ in range(400):  # until the ponderer's child is frozen (the enemy asleep)
    if any(open(f).read().strip() == "FROZEN" for f in glob.glob(mine)):
        break
    time.sleep(0.05)
"""


def _groups_of(pid: int) -> list[Path]:
    return [p for p in Path(cgroups.ROOT).glob(f"*/{cgroups.PREFIX}{pid}-*")] + [
        p for p in Path(cgroups.ROOT).glob(f"{cgroups.PREFIX}{pid}-*")]


def _processes(groups: list[Path]) -> set[str]:
    out: set[str] = set()
    for group in groups:
        for procs in group.rglob("cgroup.procs"):
            with contextlib.suppress(OSError):
                out |= set(procs.read_text().split())
    return out


@pytest.mark.skipif(not protections().cgroups or not cgroups.freezer_available(),
                    reason="needs control groups with a freezer (root)")
def test_a_frozen_child_dies_when_the_tool_ends():
    """No process of a child frozen between its calls outlives the tool's process."""
    env = {**os.environ, "TOURNAMENT_PLUGINS": "roboflag_hostile.plugin,tests.plugin_strategies",
           "PYTHONPATH": os.pathsep.join([PACKAGE, ROOT, os.environ.get("PYTHONPATH", "")])}
    tool = subprocess.Popen([sys.executable, "-c", PROGRAM], cwd=ROOT, env=env)
    tool.wait(60)
    time.sleep(2)
    groups = _groups_of(tool.pid)
    left = _processes(groups)
    # Thawed here so that the test itself leaves nothing (a frozen process cannot die).
    for group in groups:
        for state in group.rglob("freezer.state"):
            with contextlib.suppress(OSError):
                state.write_text("THAWED")
        for freeze in group.rglob("cgroup.freeze"):
            with contextlib.suppress(OSError):
                freeze.write_text("0")
    assert not left, f"processes of the tool's sandbox outlived it, frozen: {sorted(left)}"
