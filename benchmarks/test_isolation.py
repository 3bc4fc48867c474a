"""What the sandbox costs, side by side in one run. Targets: the round trip of an observation
and a decision to a sandboxed strategy under 0.2 ms median at thesis size (beside the
in-process step); a child from the template under 5 ms; the default tournament with every
strategy sandboxed at most 1.3x its wall time with every strategy in the worker."""

from __future__ import annotations

import time

import numpy as np

from tournament.game.team import Team
from tournament.play.seats import Clock, LocalSeat, ProcessSeat
from tournament.play.simple import play_match
from tournament.play.strategy import observe
from tournament.plugins.manager import arena_registry, strategy_registry
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import run_tournament
from tournament.runs.store import Store


def _states(arena, count: int = 40):
    """Defender observations from a real thesis-300 match (lp-defense against scripted)."""
    strategies = strategy_registry()
    record = play_match(arena, strategies.create("lp-defense"), strategies.create("scripted"), 3)
    d, a = record.defender_positions, record.attacker_positions
    status = [record.attacker_status(k) for k in range(len(d))]
    out = []
    for k in range(min(count, len(d) - 1)):
        prev = max(k - 1, 0)
        active = np.array([s == "active" for s in status[k]])
        out.append(observe(k, np.array(d[k]), np.ones(len(d[k]), bool), np.array(a[k]), active,
                           np.array(a[prev]), np.array(d[prev])))
    return out


def _timings(arena, spec: str, rounds: int) -> dict[str, list[float]]:
    """Per step, interleaved: the step in this process and the same step in the sandbox
    (wall times; their difference is the round trip)."""
    recipe = strategy_registry().recipe(spec, Team.DEFENDER)
    states = _states(arena)
    clock = Clock(10.0)
    local, isolated = LocalSeat(recipe, Team.DEFENDER, clock), ProcessSeat(recipe, Team.DEFENDER,
                                                                          10.0)
    out: dict[str, list[float]] = {"local": [], "isolated": []}
    rng = np.random.default_rng(0)
    with clock:
        local.start(arena, rng, None)
        isolated.start(arena, rng, None)
        try:
            for _ in range(rounds):
                for obs in states:
                    t0 = time.perf_counter()
                    local.step(obs)
                    out["local"].append(time.perf_counter() - t0)
                    t0 = time.perf_counter()
                    isolated.step(obs)
                    out["isolated"].append(time.perf_counter() - t0)
        finally:
            local.close()
            isolated.close()
    return out


def _report(benchmark, prefix: str, timings: dict[str, list[float]]) -> None:
    medians = {key: float(np.median(values)) for key, values in timings.items()}
    for key, value in medians.items():
        benchmark.extra_info[f"{prefix}_{key}_median_ms"] = round(1e3 * value, 4)
    benchmark.extra_info[f"{prefix}_round_trip_median_ms"] = round(
        1e3 * (medians["isolated"] - medians["local"]), 4)


def test_a_child_from_the_template(benchmark):
    """A sandboxed child for one seat: asked of the template until its handle is back (the
    template keeps children made ahead), and until it has its secrets and its strategy is
    made and started."""
    from multiprocessing.connection import Connection

    from tournament.play.sandbox import shared_template
    from tournament.play.seats import secrets

    arena = arena_registry().get("thesis-300")
    request = {"spec": "stay", "team": "defender", "arena": arena.to_dict(), "seed": 1,
               "board": arena.replica("defender").to_dict(), "oracle": False,
               "memory_limit": 2048, "cpu_limit": 100}
    template = shared_template()
    handles, started = [], []
    for _ in range(60):
        t0 = time.perf_counter()
        sock, handle = template.start_child(request)
        handles.append(time.perf_counter() - t0)
        conn = Connection(sock.detach())
        conn.send_bytes(secrets(request))  # the seat's secrets, to the child alone
        conn.recv_bytes()
        started.append(time.perf_counter() - t0)
        conn.close()
        template.kill(handle)
        time.sleep(0.03)  # a match's length: the template makes the next children meanwhile
    benchmark.pedantic(lambda: None, rounds=1, iterations=1)
    benchmark.extra_info["handle_median_ms"] = round(1e3 * float(np.median(handles)), 3)
    benchmark.extra_info["started_median_ms"] = round(1e3 * float(np.median(started)), 3)


def test_round_trip_per_step_stay(benchmark):
    """A strategy that does nothing: the whole isolated step is the round trip."""
    arena = arena_registry().get("thesis-300")
    timings = benchmark.pedantic(lambda: _timings(arena, "stay", 25), rounds=1, iterations=1)
    _report(benchmark, "stay", timings)


def test_round_trip_per_step_lp_defense(benchmark):
    """The thesis's LP defense at thesis size: its step beside the same step isolated."""
    arena = arena_registry().get("thesis-300")
    timings = benchmark.pedantic(lambda: _timings(arena, "lp-defense", 5), rounds=1,
                                 iterations=1)
    _report(benchmark, "lp", timings)


def test_default_tournament_with_and_without_isolation(benchmark, tmp_path):
    """The default tournament (960 matches, 2 jobs) with every strategy in the worker and with
    every strategy in the sandbox, one after the other."""
    walls: dict[str, float] = {}

    def run():
        for isolation in ("none", "process"):
            config = TournamentConfig(isolation=isolation)
            with Store(tmp_path / f"{isolation}-{time.monotonic_ns()}.sqlite") as store:
                t0 = time.perf_counter()
                result = run_tournament(store, config, jobs=2)
                walls[isolation] = time.perf_counter() - t0
                assert result.played == 960 and result.errors == result.faults == 0

    benchmark.pedantic(run, rounds=1, iterations=1)
    for isolation, wall in walls.items():
        benchmark.extra_info[f"{isolation}_s"] = round(wall, 2)
    benchmark.extra_info["ratio"] = round(walls["process"] / walls["none"], 3)
