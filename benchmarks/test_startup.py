"""Start-up of the command line (targets: ``--help``, ``--version`` and every subcommand's
``--help`` at most 2x ``python -c pass``; ``tournament play small greedy drone`` at most 1.5x
``python -c "import numpy, scipy.sparse"``), each measured beside its reference: the commands
run in turn, round after round, and each ratio is of medians."""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

SUBCOMMANDS = ("play", "plan", "run", "runs", "show", "matches", "export", "delete", "compare",
               "report", "reproduce", "bench", "replay", "arena", "arenas", "strategies",
               "predictors", "predict")


def tournament_command() -> list[str]:
    """The installed ``tournament`` script beside this interpreter, else ``-m tournament.cli``."""
    script = Path(sys.executable).with_name("tournament")
    return [str(script)] if script.exists() else [sys.executable, "-m", "tournament.cli"]


def side_by_side(commands: dict[str, list[str]], rounds: int) -> dict[str, list[float]]:
    """Wall seconds of each command, run in turn ``rounds`` times (after one warm-up round),
    so that a change in the machine's load touches them all alike. The commands may cache
    their bytecode, as an installed package's modules have it."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    times: dict[str, list[float]] = {name: [] for name in commands}
    for i in range(rounds + 1):
        for name, argv in commands.items():
            t0 = time.perf_counter()
            subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           check=True, env=env | {"COLUMNS": "100"})
            if i:
                times[name].append(time.perf_counter() - t0)
    return times


def ratios(times: dict[str, list[float]], base: str) -> dict[str, dict[str, float]]:
    """Each command's time over ``base``'s, of medians and of minimums (the minimum is what a
    passing load cannot raise: on a shared machine the steadier of the two)."""
    out: dict[str, dict[str, float]] = {}
    for label, pick in (("median", statistics.median), ("minimum", min)):
        reference = pick(times[base])
        out[label] = {name: round(pick(values) / reference, 2) for name, values in times.items()
                      if name != base}
    return out


def test_help_and_version_start_up(benchmark):
    """``--help``, ``--version`` and each subcommand's ``--help`` against ``python -c pass``."""
    tournament = tournament_command()
    commands = {"python -c pass": [sys.executable, "-c", "pass"],
                "--help": [*tournament, "--help"], "--version": [*tournament, "--version"]}
    commands |= {f"{name} --help": [*tournament, name, "--help"] for name in SUBCOMMANDS}
    times = benchmark.pedantic(side_by_side, args=(commands, 9), rounds=1, iterations=1)
    of = ratios(times, "python -c pass")
    info = benchmark.extra_info
    info["python_pass_ms"] = round(1e3 * statistics.median(times["python -c pass"]), 1)
    info["ratio_to_python_pass"] = of["median"]
    info["worst"] = max(of["median"].values())
    info["worst_of_minimums"] = max(of["minimum"].values())
    info["target"] = 2.0


def test_play_start_up(benchmark):
    """``tournament play small greedy drone`` against importing numpy and scipy.sparse (and
    against the same import ended as the command ends)."""
    base, play = "import numpy, scipy.sparse", "play small greedy drone"
    # the command skips the collector's passes at exit (``tournament.cli.entry``): the same
    # done to the reference shows what is left of the command's own work
    frozen = "import numpy, scipy.sparse, gc; gc.freeze()"
    commands = {base: [sys.executable, "-c", base], frozen: [sys.executable, "-c", frozen],
                play: [*tournament_command(), "play", "small", "greedy", "drone"]}
    times = benchmark.pedantic(side_by_side, args=(commands, 9), rounds=1, iterations=1)
    of, of_frozen = ratios(times, base), ratios(times, frozen)
    info = benchmark.extra_info
    info["numpy_scipy_ms"] = round(1e3 * statistics.median(times[base]))
    info["numpy_scipy_frozen_ms"] = round(1e3 * statistics.median(times[frozen]))
    info["play_ms"] = round(1e3 * statistics.median(times[play]))
    info["ratio"] = of["median"][play]
    info["ratio_of_minimums"] = of["minimum"][play]
    info["ratio_to_frozen_reference"] = of_frozen["median"][play]
    info["target"] = 1.5
