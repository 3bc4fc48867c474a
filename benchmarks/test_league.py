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
import pytest

from benchmarks.kept import kept_folder
from tournament.runs.config import TournamentConfig
from tournament.runs.league import League, LeagueOptions, Stats, Twins, find_twins, ranking
from tournament.runs.population import builtin_population
from tournament.runs.runner import run_tournament
from tournament.runs.store import Store

TOP = 5
SEEDS = 10
UNIFORM_REPEATS = 20
BATCH = 150
"""Matches the league chooses between two assessments."""
RESOLUTION = 0.01
"""Infiltrations per match the comparison does not resolve (4 in a strategy's 400 matches;
the round robin's own 95 % seed-bootstrap interval of its fifth attacker's score is 0.26 to
0.55)."""


def population_config(name: str, seed: int = 0) -> TournamentConfig:
    """The benchmark's population as a configuration (its strategies sorted, as the league
    keeps them), its matches' seeds drawn from tournament seed ``seed``."""
    defenders, attackers = builtin_population(40, 40)
    return TournamentConfig(defenders=tuple(sorted(defenders)),
                            attackers=tuple(sorted(attackers)), arenas=("small",),
                            seeds=SEEDS, seed=seed, name=name)


def reference(store: Store, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The full round robin (played once, then reused): per pairing and seed index the
    infiltrations and the play fingerprint, (defenders, attackers, seeds) each."""
    config = population_config("reference" if seed == 0 else f"reference-{seed}", seed)
    run = run_tournament(store, config, jobs=os.cpu_count() or 1).run
    index_d = {n: i for i, n in enumerate(config.defenders)}
    index_a = {n: i for i, n in enumerate(config.attackers)}
    values = np.full((len(index_d), len(index_a), SEEDS), np.nan)
    fingerprints = np.zeros(values.shape, dtype=np.int64)
    for m in store.summary_rows(run.id):
        at = index_d[m["defender"]], index_a[m["attacker"]], m["seed_index"]
        values[at], fingerprints[at] = m["infiltrations"], m["fingerprint"]
    assert not np.isnan(values).any()
    return values, fingerprints


def correct(answer: dict[str, Any], truth: dict[str, Any], resolution: float = RESOLUTION
            ) -> dict[str, bool]:
    """Whether an answer is the round robin's: the same Nash support of each team (to
    within ``resolution``, as both were computed), and a top 5 of each team that holds every
    strategy the round robin puts better than its sixth by more than ``resolution`` and none
    it puts worse than its fifth by more (with 0: one of the round robin's top 5s, ties at
    the fifth place either way)."""
    out = {}
    for team in ("defenders", "attackers"):
        out[f"nash_{team}"] = bool(np.array_equal(answer["nash"]["support"][team],
                                                  truth["nash"]["support"][team]))
        scores = truth["scores"][team] * (1 if team == "defenders" else -1)
        fifth, sixth = np.sort(scores)[TOP - 1:TOP + 1]
        chosen = np.zeros(len(scores), dtype=bool)
        chosen[answer["top"][team]] = True
        sure_in = scores < sixth - resolution - 1e-12
        sure_out = scores > fifth + resolution + 1e-12
        out[f"top_{team}"] = bool(chosen[sure_in].all() and not chosen[sure_out].any())
    return out


def uniform(values: np.ndarray, budget: int, rng: np.random.Generator,
            fingerprints: np.ndarray | None = None) -> dict[str, Any]:
    """The answer of ``budget`` matches drawn uniformly from the round robin's (unplayed
    pairings predicted alike, by the league's estimate; with ``fingerprints``, strategies
    that played alike taken as one, as the league takes them)."""
    n_d, n_a, k = values.shape
    stats = Stats(n_d, n_a, k, 2)
    for flat in rng.choice(values.size, size=budget, replace=False):
        d, a, s = np.unravel_index(flat, values.shape)
        stats.add(int(d), int(a), int(s), float(values[d, a, s]),
                  None if fingerprints is None else int(fingerprints[d, a, s]))
    twins = find_twins(stats) if fingerprints is not None else Twins.none(n_d, n_a)
    mean = stats.pooled(twins).estimate()[0][np.ix_(twins.defenders, twins.attackers)]
    return ranking(mean, TOP, ("nash", "top"), RESOLUTION)


def replay(store: Store, options: LeagueOptions, truth: dict[str, Any],
           strict: dict[str, Any] | None = None, seed: int = 0
           ) -> tuple[League, Any, list[tuple[int, dict[str, bool], dict[str, bool]]]]:
    """The league of the population (tournament seed ``seed``) played afresh into the store
    (each match a copy of the stored round robin's), with, after each batch, the matches it
    has used and whether its answer is the round robin's (at the resolution, and exactly)."""
    trace: list[tuple[int, dict[str, bool], dict[str, bool]]] = []

    def on_batch(league: League) -> None:
        mean = league.estimate()
        trace.append((league.stats.used,
                      correct(ranking(mean, TOP, ("nash", "top"), RESOLUTION), truth),
                      correct(ranking(mean, TOP, ("nash", "top")), strict, 0.0)
                      if strict is not None else {}))

    name = "league" if seed == 0 else f"league-{seed}"
    previous = store.find_run(name)
    if previous is not None:
        store.delete_run(previous.id)
    league = League(store, population_config(name, seed), options, executor="serial",
                    on_batch=on_batch)
    return league, league.run(), trace


def needed(trace: list[tuple[int, dict[str, bool], dict[str, bool]]], which: int = 1,
           key: str | None = None) -> int | None:
    """The matches used from which the answer (or its part ``key``) stays right."""
    answers = [(used, right if which == 1 else exact) for used, right, exact in trace]
    return next((used for i, (used, _) in enumerate(answers)
                 if all(all(a.values()) if key is None else a[key] for _, a in answers[i:])),
                None)


@pytest.fixture(scope="module")
def league_folder(request, tmp_path_factory) -> Path:
    """Where the round robins are stored: pytest's cache folder, so that they are played once,
    or a folder of this run's where there is no cache (``tournament bench``)."""
    return kept_folder(request, tmp_path_factory, "league")


def test_league_recovers_the_round_robin(benchmark, league_folder):
    """Matches the league needs for the round robin's Nash support and top 5 of each team,
    as a fraction of the round robin's, beside uniform sampling at the same budget."""
    cache = league_folder
    with Store(cache / "reference.sqlite") as store:
        values, fingerprints = reference(store)
        full = values.size
        truth = ranking(values.mean(axis=2), TOP, ("nash", "top"), RESOLUTION)
        strict = ranking(values.mean(axis=2), TOP, ("nash", "top"))
        trace: list[tuple[int, dict[str, bool], dict[str, bool]]] = []

        def play() -> Any:
            league, result, steps = replay(
                store, LeagueOptions(batch=BATCH, top=TOP, resolution=RESOLUTION,
                                     order_seed=0), truth, strict)
            trace[:] = steps
            return league, result

        league, result = benchmark.pedantic(play, rounds=1, iterations=1)
    final = correct(ranking(league.estimate(), TOP, ("nash", "top"), RESOLUTION), truth)

    at_20 = [t[1] for t in trace if t[0] <= 0.2 * full]
    twins = league.twins
    names = {"defenders": league.config.defenders, "attackers": league.config.attackers}
    info = benchmark.extra_info
    info.update(full=full, resolution=RESOLUTION, stopped=result.stopped,
                used=result.stats.used, played=result.played, reused=result.reused,
                used_fraction=round(result.stats.used / full, 4), answer_at_stop=final,
                needed=needed(trace), needed_fraction=_fraction(needed(trace), full),
                needed_fraction_by_part={k: _fraction(needed(trace, 1, k), full) for k in final},
                strict_needed_fraction=_fraction(needed(trace, 2), full),
                strict_needed_fraction_by_part={k: _fraction(needed(trace, 2, k), full)
                                                for k in final},
                league_at_20_percent=at_20[-1] if at_20 else None,
                support_defenders=int(truth["nash"]["support"]["defenders"].sum()),
                support_attackers=int(truth["nash"]["support"]["attackers"].sum()),
                classes={"defenders": int(twins.defenders.max()) + 1,
                         "attackers": int(twins.attackers.max()) + 1},
                twins={team: [[names[team][i] for i in m] for m in twins.members(team)
                              if len(m) > 1] for team in names})
    rng = np.random.default_rng(1)
    for label, budget in (("stop", result.stats.used), ("20_percent", int(0.2 * full)),
                          ("needed", needed(trace))):
        if budget:
            for kind, prints in (("uniform", None), ("uniform_with_twins", fingerprints)):
                hits = [correct(uniform(values, budget, rng, prints), truth)
                        for _ in range(UNIFORM_REPEATS)]
                info[f"{kind}_at_{label}"] = {key: sum(h[key] for h in hits) / len(hits)
                                              for key in hits[0]}
    info["trace"] = [(used, sum(ok.values())) for used, ok, _ in trace]
    print({k: v for k, v in info.items() if k != "trace"})


OTHER_LEAGUE_SEEDS = (1, 2, 3)
"""Seeds of the league's draws and probes (``LeagueOptions.seed``) replayed beside seed 0."""
SECOND_TOURNAMENT_SEED = 1
"""The second round robin: the same population, its matches' seeds from this tournament
seed (other starts, scripts and draws: another game, with other ties)."""


def test_league_on_other_seeds_and_a_second_round_robin(benchmark, league_folder):
    """The first benchmark's league with other seeds of its own draws and probes on the same
    round robin, and with seeds 0 to 3 on a second round robin of the same population: per
    league, where it stopped, from when its answer was right, and whether it was right at
    the stop (the league must not stop wrong more often than its confidence allows)."""
    cache = league_folder
    runs = [(0, k) for k in OTHER_LEAGUE_SEEDS]
    runs += [(SECOND_TOURNAMENT_SEED, k) for k in (0, *OTHER_LEAGUE_SEEDS)]
    out: dict[str, Any] = {}

    def play() -> None:
        with Store(cache / "reference.sqlite") as store:
            for tournament_seed, seed in runs:
                values, _ = reference(store, tournament_seed)
                truth = ranking(values.mean(axis=2), TOP, ("nash", "top"), RESOLUTION)
                league, result, trace = replay(
                    store, LeagueOptions(batch=BATCH, top=TOP, resolution=RESOLUTION,
                                         seed=seed, order_seed=seed), truth,
                    seed=tournament_seed)
                final = correct(ranking(league.estimate(), TOP, ("nash", "top"),
                                        RESOLUTION), truth)
                out[f"tournament_seed={tournament_seed},league_seed={seed}"] = {
                    "stopped": result.stopped,
                    "used_fraction": _fraction(result.stats.used, values.size),
                    "needed_fraction": _fraction(needed(trace), values.size),
                    "right_at_stop": all(final.values()), "answer_at_stop": final}

    benchmark.pedantic(play, rounds=1, iterations=1)
    benchmark.extra_info.update(out)
    for key, figures in out.items():
        print(key, figures)


def _fraction(used: int | None, full: int) -> float | None:
    return None if used is None else round(used / full, 4)


def test_league_memory_is_flat_in_the_matches_stored(benchmark, league_folder):
    """Peak memory of a league resumed from the round robin's run (16,000 stored matches,
    streamed into per-pairing statistics) beside that of its statistics' arrays."""
    import tracemalloc

    cache = league_folder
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
    arrays = sum(a.nbytes for a in (stats.n, stats.s1, stats.played, stats.value,
                                    stats.fingerprint, stats.by_attacker, stats.by_defender))
    assert stats.used == run.stored == 16_000
    benchmark.extra_info.update(stored=run.stored, peak_bytes=peak, stats_bytes=arrays,
                                peak_bytes_per_stored_match=round(peak / run.stored, 1))
    print(dict(benchmark.extra_info))
