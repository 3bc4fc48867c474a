"""Planner speed (issue targets: thesis-300, N_p = 6, 3 v 3, one planning step with predict,
build, solve and round: glop < 10 ms, flow < 1 ms; 100 x 100, N_p = 20: glop < 2 s,
flow < 0.5 s). States come from real matches, so they look like what a planner meets.

``test_backends_side_by_side`` times every backend on the same states in one run, so the
ratios between them hold whatever the machine's speed.
"""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from tournament import Observation, Team
from tournament.play.simple import play_match
from tournament.plugins.manager import arena_registry, strategy_registry

BACKENDS = ("glop", "highs", "flow", "milp")


@pytest.fixture(scope="module")
def registry():
    return strategy_registry()


@pytest.fixture(scope="module")
def thesis():
    return arena_registry().get("thesis-300")


def observations(arena, registry, team, defender, attacker, seeds):
    """Every observation ``team`` had in matches between the two strategies."""
    out = []
    for seed in seeds:
        record = play_match(arena, registry.create(defender), registry.create(attacker), seed)
        for step in range(record.steps):
            d = np.array(record.defender_positions[step])
            a = np.array(record.attacker_positions[step])
            d_prev = np.array(record.defender_positions[max(step - 1, 0)])
            a_prev = np.array(record.attacker_positions[max(step - 1, 0)])
            active = np.array([s == "active" for s in record.attacker_status(step)])
            if not active.any():
                continue
            if team is Team.DEFENDER:
                out.append(Observation(step, d, np.ones(len(d), bool), a, active, a_prev, d_prev))
            else:
                out.append(Observation(step, a, active, d, np.ones(len(d), bool), d_prev, a_prev))
    return out


@pytest.fixture(scope="module")
def defense_states(thesis, registry):
    return observations(thesis, registry, Team.DEFENDER, "lp-defense", "scripted", range(6))


@pytest.fixture(scope="module")
def attack_states(thesis, registry):
    return observations(thesis, registry, Team.ATTACKER, "lp-defense", "lp-attack", range(3))


def planner(registry, spec, arena, team):
    strategy = registry.create(spec)
    strategy.start(arena, team, np.random.default_rng(0))
    return strategy


@pytest.mark.parametrize("backend", BACKENDS)
def test_defense_step(benchmark, registry, thesis, defense_states, backend):
    """One lp-defense planning step (predict + build + solve + round), g-alt, N_p = 6."""
    strategy = planner(registry, f"lp-defense:backend={backend}", thesis, Team.DEFENDER)
    states = itertools.cycle(defense_states)
    strategy.step(defense_states[0])
    decision = benchmark(lambda: strategy.step(next(states)))
    benchmark.extra_info["states"] = len(defense_states)
    assert decision.figures["status"].startswith("optimal")


@pytest.mark.parametrize("reduction", ["none", "reach", "bounds"])
def test_defense_step_by_reduction(benchmark, registry, thesis, defense_states, reduction):
    """lp-defense with GLOP under each exact reduction of the LP."""
    strategy = planner(registry, f"lp-defense:reduction={reduction}", thesis, Team.DEFENDER)
    states = itertools.cycle(defense_states[:20])
    strategy.step(defense_states[0])
    decision = benchmark.pedantic(lambda: strategy.step(next(states)), rounds=20, iterations=1)
    benchmark.extra_info["variables"] = decision.figures["variables"]


@pytest.mark.parametrize("backend", ["glop", "flow"])
def test_attack_step(benchmark, registry, thesis, attack_states, backend):
    """One lp-attack planning step (g-attack prediction), N_p = 6."""
    strategy = planner(registry, f"lp-attack:backend={backend}", thesis, Team.ATTACKER)
    states = itertools.cycle(attack_states)
    strategy.step(attack_states[0])
    benchmark(lambda: strategy.step(next(states)))


def test_backends_side_by_side(benchmark, registry, thesis, defense_states):
    """Every backend on the same states, interleaved; medians and ratios to glop in extra_info."""
    planners = {b: planner(registry, f"lp-defense:backend={b}", thesis, Team.DEFENDER)
                for b in BACKENDS}
    for p in planners.values():
        p.step(defense_states[0])
    times = {b: [] for b in BACKENDS}

    def sweep():
        for obs in defense_states[:30]:
            for backend, p in planners.items():
                t0 = time.perf_counter()
                p.step(obs)
                times[backend].append(time.perf_counter() - t0)

    benchmark.pedantic(sweep, rounds=3, iterations=1)
    medians = {b: float(np.median(v)) for b, v in times.items()}
    benchmark.extra_info["median_ms"] = {b: round(1e3 * m, 3) for b, m in medians.items()}
    benchmark.extra_info["ratio_to_glop"] = {b: round(m / medians["glop"], 3)
                                             for b, m in medians.items()}


@pytest.mark.parametrize("backend", ["glop", "flow"])
def test_grid_100_horizon_20(benchmark, registry, grid_100, backend):
    """10,000 sectors, N_p = 20, 3 v 3: one lp-defense planning step."""
    own = np.array(grid_100.defenders.start)
    rng = np.random.default_rng(0)
    enemies = [grid_100.attackers.sample(rng) for _ in range(3)]
    strategy = planner(registry, f"lp-defense:horizon=20,backend={backend}", grid_100,
                       Team.DEFENDER)
    states = itertools.cycle([Observation(0, own, np.ones(3, bool), e, np.ones(3, bool), e, own)
                              for e in enemies])
    strategy.step(next(states))
    decision = benchmark.pedantic(lambda: strategy.step(next(states)), rounds=3, iterations=1)
    benchmark.extra_info["variables"] = decision.figures["variables"]
