"""dlp's distributed defense against the centralised LP on the same states (issue #14):
the value the distributed first moves leave against the centralised optimum, and the time
per defender against the centralised step."""

from __future__ import annotations

import time

import numpy as np
import pytest

from tournament import Team
from tournament.planning.lp_backends import solve_step
from tournament.planning.predictor import Situation
from tournament.plugins.manager import arena_registry, strategy_registry

from .test_planners import observations

CENTRAL = "lp-defense:horizon=4,w_a=0.99,w_lz=0.01"  # dlp's objective, one planner


def value_of_first_moves(arena, reward, moves, horizon) -> float:
    """The centralised objective's best value once the first moves are fixed: stage 1's
    reward at the moved-to sectors plus the optimum from there over the other stages."""
    first = float(reward[0][np.asarray(moves)].sum())
    if horizon == 1:
        return first
    rest = solve_step(arena, Team.DEFENDER, horizon - 1, [np.asarray(moves)], [reward[1:]])
    return first - rest.objective


@pytest.mark.parametrize("arena_name", ["dlp-9v4", "thesis-300"])
def test_distributed_against_centralised(benchmark, arena_name):
    registry = strategy_registry()
    arena = arena_registry().get(arena_name)
    states = observations(arena, registry, Team.DEFENDER, CENTRAL, "lp-attack", range(4))
    central = registry.create(CENTRAL)
    central.start(arena, Team.DEFENDER, np.random.default_rng(0))
    variants = {"all": registry.create("dlp-defense"),
                "local": registry.create("dlp-defense:sense=local")}
    for v in variants.values():
        v.start(arena, Team.DEFENDER, np.random.default_rng(0))
    out = {"central_s": [], **{f"{k}_per_defender_s": [] for k in variants},
           **{f"{k}_ratio": [] for k in variants}}

    def run():
        for obs in states:
            active = np.flatnonzero(obs.enemy_active)
            prediction = central.predictor.predict(
                arena, Situation(obs.enemy[active], Team.ATTACKER,
                                 enemy_prev=obs.enemy_prev[active], own=obs.own), 4)
            reward = 0.99 * prediction.sum(axis=1) + 0.01 * arena.lz_mask[None, :]
            t0 = time.perf_counter()
            best = -central.solve([np.asarray(obs.own)], [reward]).objective
            out["central_s"].append(time.perf_counter() - t0)
            for key, strategy in variants.items():
                decision = strategy.step(obs)
                out[f"{key}_per_defender_s"].append(decision.figures["time_per_defender_s"])
                if best > 0:  # a state worth nothing has no ratio
                    got = value_of_first_moves(arena, reward, decision.destinations, 4)
                    out[f"{key}_ratio"].append(got / best)

    benchmark.pedantic(run, rounds=1, iterations=1)
    benchmark.extra_info["states"] = len(states)
    benchmark.extra_info["central_step_ms"] = round(1e3 * float(np.median(out["central_s"])), 3)
    for key in variants:
        ratio = np.array(out[f"{key}_ratio"])
        benchmark.extra_info[f"{key}_per_defender_ms"] = round(
            1e3 * float(np.median(out[f"{key}_per_defender_s"])), 3)
        benchmark.extra_info[f"{key}_value_ratio_mean"] = round(float(ratio.mean()), 4)
        benchmark.extra_info[f"{key}_value_ratio_min"] = round(float(ratio.min()), 4)
        benchmark.extra_info[f"{key}_optimal_share"] = round(float(np.mean(ratio > 1 - 1e-6)), 3)
