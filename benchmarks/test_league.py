"""The league against the full round robin (goal: the round robin's Nash support and each
team's top 5 from at most 20 % of its matches), side by side with uniform sampling at the
same budget.

Population: 40 defender and 40 attacker variants of the cheap built-ins' parameters
(``tournament.runs.population.builtin_population``), on ``small``, 10 seeds: 16,000 matches. The
round robin is played once into the pytest cache's database (minutes) and reused from there
by identity; the league then plays into the same database, so each of its matches is a copy
of the round robin's (the one it would have played: same identity), and what it needs is
counted in matches used.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from tournament.runs.config import TournamentConfig
from tournament.runs.league import League, LeagueOptions, Stats, ranking
from tournament.runs.population import builtin_population
from tournament.runs.runner import run_tournament
from tournament.runs.store import Store

TOP = 5
SEEDS = 10
UNIFORM_REPEATS = 20


def population_config(name: str) -> TournamentConfig:
    """The benchmark's population as a configuration (its strategies sorted, as the league
    keeps them)."""
    defenders, attackers = builtin_population(40, 40)
    return TournamentConfig(defenders=tuple(sorted(defenders)),
                            attackers=tuple(sorted(attackers)), arenas=("small",),
                            seeds=SEEDS, name=name)


def reference(store: Store) -> np.ndarray:
    """The full round robin (played once, then reused): per pairing and seed index the
    infiltrations, (defenders, attackers, seeds)."""
    config = population_config("reference")
    run = run_tournament(store, config, jobs=os.cpu_count() or 1).run
    index_d = {n: i for i, n in enumerate(config.defenders)}
    index_a = {n: i for i, n in enumerate(config.attackers)}
    values = np.full((len(index_d), len(index_a), SEEDS), np.nan)
    for m in store.summary_rows(run.id):
        values[index_d[m["defender"]], index_a[m["attacker"]], m["seed_index"]] = (
            m["infiltrations"])
    assert not np.isnan(values).any()
    return values


def correct(answer: dict[str, Any], truth: dict[str, Any]) -> dict[str, bool]:
    """Whether an answer is the round robin's: the same Nash support of each team, and a top
    5 of each team that is one of the round robin's (ties at the fifth place either way)."""
    out = {}
    for team in ("defenders", "attackers"):
        out[f"nash_{team}"] = bool(np.array_equal(answer["nash"][team] > 0,
                                                  truth["nash"][team] > 0))
        scores = truth["scores"][team] * (1 if team == "defenders" else -1)
        fifth = np.sort(scores)[TOP - 1]
        out[f"top_{team}"] = bool(all(scores[i] <= fifth + 1e-12 for i in answer["top"][team]))
    return out


def uniform(values: np.ndarray, budget: int, rng: np.random.Generator) -> dict[str, Any]:
    """The answer of ``budget`` matches drawn uniformly from the round robin's (unplayed
    pairings predicted alike, by the league's estimate)."""
    n_d, n_a, k = values.shape
    stats = Stats(n_d, n_a, k, 2)
    for flat in rng.choice(values.size, size=budget, replace=False):
        d, a, s = np.unravel_index(flat, values.shape)
        stats.add(int(d), int(a), int(s), float(values[d, a, s]))
    return ranking(stats.estimate()[0], TOP, ("nash", "top"))


def test_league_recovers_the_round_robin(benchmark, request):
    """Matches the league needs for the round robin's Nash support and top 5 of each team,
    as a fraction of the round robin's, beside uniform sampling at the same budget."""
    cache = Path(request.config.cache.mkdir("league"))
    with Store(cache / "reference.sqlite") as store:
        values = reference(store)
        full = values.size
        truth = ranking(values.mean(axis=2), TOP, ("nash", "top"))
        trace: list[tuple[int, dict[str, bool]]] = []

        def on_batch(league: League) -> None:
            answer = ranking(league.stats.estimate()[0], TOP, ("nash", "top"))
            trace.append((league.stats.used, correct(answer, truth)))

        def play() -> Any:
            trace.clear()
            previous = store.find_run("league")
            if previous is not None:
                store.delete_run(previous.id)
            league = League(store, population_config("league"),
                            LeagueOptions(batch=400, top=TOP), executor="serial",
                            on_batch=on_batch)
            return league.run()

        result = benchmark.pedantic(play, rounds=1, iterations=1)
    final = correct(ranking(result.stats.estimate()[0], TOP, ("nash", "top")), truth)
    needed = next((used for i, (used, ok) in enumerate(trace)
                   if all(all(o.values()) for _, o in trace[i:])), None)
    parts = {key: next((round(used / full, 4) for i, (used, _) in enumerate(trace)
                        if all(o[key] for _, o in trace[i:])), None) for key in trace[0][1]}
    at_20 = [ok for used, ok in trace if used <= 0.2 * full]
    rng = np.random.default_rng(1)
    info = benchmark.extra_info
    info.update(full=full, stopped=result.stopped, used=result.stats.used,
                played=result.played, reused=result.reused,
                used_fraction=round(result.stats.used / full, 4), answer_at_stop=final,
                needed=needed, needed_fraction=None if needed is None else round(
                    needed / full, 4),
                needed_fraction_by_part=parts,
                league_at_20_percent=at_20[-1] if at_20 else None,
                support_defenders=int((truth["nash"]["defenders"] > 0).sum()),
                support_attackers=int((truth["nash"]["attackers"] > 0).sum()))
    for label, budget in (("stop", result.stats.used), ("20_percent", int(0.2 * full)),
                          ("needed", needed)):
        if budget:
            hits = [correct(uniform(values, budget, rng), truth)
                    for _ in range(UNIFORM_REPEATS)]
            info[f"uniform_at_{label}"] = {key: sum(h[key] for h in hits) / len(hits)
                                           for key in hits[0]}
    info["trace"] = [(used, sum(ok.values())) for used, ok in trace]
    print({k: v for k, v in info.items() if k != "trace"})


def test_league_memory_is_flat_in_the_matches_stored(benchmark, request):
    """Peak memory of a league resumed from the round robin's run (16,000 stored matches,
    streamed into per-pairing statistics) beside that of its statistics' arrays."""
    import tracemalloc

    cache = Path(request.config.cache.mkdir("league"))
    with Store(cache / "reference.sqlite") as store:
        reference(store)
        league = League(store, population_config("reference"), LeagueOptions(),
                        executor="serial")

        def resume() -> Any:
            tracemalloc.start()
            run, stats = league._open()
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            return run, stats, peak

        run, stats, peak = benchmark.pedantic(resume, rounds=1, iterations=1)
    arrays = sum(a.nbytes for a in (stats.n, stats.s1, stats.played, stats.by_attacker,
                                    stats.by_defender))
    assert stats.used == run.stored == 16_000
    benchmark.extra_info.update(stored=run.stored, peak_bytes=peak, stats_bytes=arrays,
                                peak_bytes_per_stored_match=round(peak / run.stored, 1))
    print(dict(benchmark.extra_info))
