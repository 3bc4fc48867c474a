"""The Cornell-like engine (target: a 300-sector, 3 v 3 match with a baseline strategy
under 0.5 s), and what lag compensation recovers on it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tournament.game.engine_options import CornellOptions
from tournament.output.thesis import compensated, experiments
from tournament.play.cornell import play_cornell
from tournament.plugins.manager import arena_registry, strategy_registry
from tournament.runs.summary import bootstrap_ci


@pytest.mark.parametrize(("defender", "attacker", "latency"), [
    ("greedy", "scripted", 0.0), ("assign", "drone", 0.0), ("greedy", "scripted", 1.0),
    ("assign", "random-walk", 1.0)])
def test_cornell_match(benchmark, defender, attacker, latency):
    arena = arena_registry().get("thesis-300")
    registry = strategy_registry()
    seeds = itertools.count()
    options = CornellOptions(latency=latency, drop=0.1 if latency else 0.0)
    record = benchmark(lambda: play_cornell(arena, registry.create(defender),
                                            registry.create(attacker), next(seeds), options))
    assert record.status == "normal"
    benchmark.extra_info["steps"] = record.steps


def test_lag_compensation_at_half_a_period(benchmark):
    """Interceptions of 3 (mean and 95 % interval over seeds) of the thesis's defense
    against scripted paths with half a period of latency: as the thesis plans, with
    ``lag=orders``, as ``reproduce``'s sweep compensates, and ``pursuit`` with and without
    its lag compensation (target: at least 2.5), 400 seeds."""
    arena = arena_registry().get("thesis-300")
    registry = strategy_registry()
    thesis = next(e for e in experiments() if e.id == "fig-5.2").defender
    specs = {"thesis": thesis, "lag_orders": compensated(thesis, {"lag": "orders"}),
             "compensated": compensated(thesis), "pursuit": "pursuit",
             "pursuit_lag_none": "pursuit:lag=none"}
    options = CornellOptions(latency=0.5)
    seeds = np.arange(400)
    got: dict[str, list[int]] = {key: [] for key in specs}

    def sweep():
        for seed in seeds.tolist():
            for key, spec in specs.items():
                record = play_cornell(arena, registry.create(spec), registry.create("scripted"),
                                      seed, options, time_limit=None, keep_trajectories=False)
                got[key].append(sum(e.kind == "interception" for e in record.events))

    benchmark.pedantic(sweep, rounds=1, iterations=1)
    for key, values in got.items():
        mean, low, high = bootstrap_ci(np.array(values, dtype=float), seeds)
        benchmark.extra_info[f"{key}_interceptions"] = [round(mean, 3), round(low, 3),
                                                        round(high, 3)]
