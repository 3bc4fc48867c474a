"""Defender step cost in play (issue target: a defender stronger than ``assign`` at under
10 ms per step at thesis size): ``assign`` and its model variants on ``thesis-300`` against
the thesis's LP attack, the recommended one, drones and scripted paths, and ``pursuit`` (its
capture game is solved in ``start``, once per arena and process: timed on its own), the
planning time of every step of whole matches (the variants keep state from step to step),
matches interleaved by seed."""

from __future__ import annotations

import time

import numpy as np

from tournament.planning.feedback import route_kernel
from tournament.play.simple import play_match
from tournament.plugins.manager import arena_registry, strategy_registry
from tournament.strategies.lp import RECOMMENDED_ATTACK
from tournament.strategies.pursuit import capture_values

DEFENDERS = ("assign", "assign:model=adaptive", "assign:known=lp,model=adaptive",
             "assign:cover=2,known=lp,model=adaptive",
             "assign:cover=2,known=lp,lookahead=40,model=adaptive", "pursuit")
ATTACKERS = ("lp-attack", RECOMMENDED_ATTACK, "drone", "scripted")


def test_defender_step_in_play(benchmark):
    """Mean, median and p95 ms per defender step over 10 seeds of each attacker."""
    registry = strategy_registry()
    thesis = arena_registry().get("thesis-300")
    times: dict[str, list[float]] = {d: [] for d in DEFENDERS}

    def play():
        for seed in range(10):
            for attacker in ATTACKERS:
                for defender in DEFENDERS:
                    record = play_match(thesis, registry.create(defender),
                                        registry.create(attacker), seed)
                    times[defender].extend(record.planning_time["defender"])

    benchmark.pedantic(play, rounds=1, iterations=1)
    for defender, values in times.items():
        ms = 1e3 * np.array(values)
        key = defender.replace("assign:", "").replace(",", "_").replace("=", "-") or "assign"
        benchmark.extra_info[f"{key}_mean_ms"] = round(float(ms.mean()), 3)
        benchmark.extra_info[f"{key}_median_ms"] = round(float(np.median(ms)), 3)
        benchmark.extra_info[f"{key}_p95_ms"] = round(float(np.percentile(ms, 95)), 3)
    solve = []
    for _ in range(5):
        t0 = time.perf_counter()
        capture_values(thesis, route_kernel(thesis, 0.3))
        solve.append(time.perf_counter() - t0)
    benchmark.extra_info["pursuit_capture_game_s"] = round(float(np.median(solve)), 3)
