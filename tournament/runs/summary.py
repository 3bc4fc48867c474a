"""What a tournament's stored matches say: pair tables, leaderboards, planning times, with
95 % bootstrap confidence intervals over seeds."""

from __future__ import annotations

import math
import sys
from collections import defaultdict
from collections.abc import Collection, Iterable
from itertools import pairwise
from typing import Any

import numpy as np

from tournament.errors import SpecError
from tournament.runs.match_table import (
    TEAMS,
    MatchTable,
    abnormal,
    first_code_order,
    groups,
    scored,
    sorted_ints,
)
from tournament.runs.metagame import metagame
from tournament.runs.summary_cache import SUMMARY_VERSION, run_summary  # noqa: F401 (moved there)
from tournament.text import did_you_mean

BOOTSTRAP = 2000
"""Bootstrap resamples per interval (seeded: the same data gives the same intervals)."""
BOOTSTRAP_SEEDS = 1000
"""Above this many seeds the interval is the normal one from the seed-clustered standard
error: the bootstrap's own limit there, and ``BOOTSTRAP`` resamples of every seed would cost
seconds per cell in a run of 100,000 matches."""
PLANNING_SAMPLE = 4000
"""Planning-time quantiles and LP figures of a run are read from at most this many matches
(every k-th one); the mean and the largest planning time use every match."""


def bootstrap_ci(values: np.ndarray, seeds: np.ndarray, *, level: float = 0.95,
                 rounds: int = BOOTSTRAP) -> tuple[float, float, float]:
    """(mean, low, high): the mean of ``values`` and a percentile interval from resampling
    whole seeds (all matches of a seed index stay together) with replacement."""
    values = np.asarray(values, dtype=np.float64)
    if len(values) == 0:
        return float("nan"), float("nan"), float("nan")
    labels, group = np.unique(np.asarray(seeds), return_inverse=True)
    k = len(labels)
    sums = np.bincount(group, weights=values, minlength=k)
    counts = np.bincount(group, minlength=k).astype(np.float64)
    mean = float(values.mean())
    if k < 2:
        return mean, mean, mean
    if k > BOOTSTRAP_SEEDS:
        from statistics import NormalDist

        residual = sums - mean * counts  # the ratio estimator, linearised per seed
        se = float(np.sqrt(k / (k - 1) * np.sum(residual**2)) / counts.sum())
        z = NormalDist().inv_cdf((1 + level) / 2)
        return mean, mean - z * se, mean + z * se
    rng = np.random.default_rng(0)
    draw = rng.integers(0, k, size=(rounds, k))
    means = sums[draw].sum(axis=1) / counts[draw].sum(axis=1)
    low, high = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    return mean, float(low), float(high)


def _stat(values: np.ndarray, seeds: np.ndarray) -> dict[str, float]:
    mean, low, high = bootstrap_ci(values, seeds)
    return {"mean": mean, "low": low, "high": high, "n": len(values)}


Matches = MatchTable | Iterable[dict[str, Any]]
"""Matches as dicts (stored matches, or ``Store.summary_rows``) or a ``MatchTable``."""

def _pairing(table: MatchTable) -> list[np.ndarray]:
    return [table.codes(k)[1] for k in ("arena", "defender", "attacker")]


def _once(table: MatchTable) -> tuple[np.ndarray, np.ndarray]:
    """The rows kept by ``collapse_identical`` in its order, and for each the number of seeds
    of a pairing that never varied (0 for the others)."""
    pairing = _pairing(table)
    _, members = groups(pairing)
    fingerprint = table.codes("fingerprint")[1]
    kept, identical = [], []
    for rows in members:
        same = len(rows) > 1 and (fingerprint[rows] == fingerprint[rows[0]]).all()
        kept.append(rows[:1] if same else rows)
        identical.append(np.full(len(kept[-1]), len(rows) if same else 0))
    if not kept:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(kept), np.concatenate(identical)


def collapse_identical(matches: Matches) -> list[dict[str, Any]]:
    """The matches with each pairing (arena, defender, attacker) that played the same match
    on every seed kept once, marked ``identical`` with the number of seeds: a deterministic
    pairing on fixed starts is one observation, however many seeds replay it."""
    table = MatchTable.of(matches)
    rows, identical = _once(table)
    source = table.dicts()
    return [{**source[r], "identical": int(n)} if n else source[r]
            for r, n in zip(rows, identical, strict=True)]


def _pair_table(table: MatchTable, rows: np.ndarray, identical: np.ndarray) -> dict[str, Any]:
    arena_names, arena = table.codes("arena")
    defenders, defender = table.codes("defender")
    attackers, attacker = table.codes("attacker")
    infiltrations, interceptions = table.values("infiltrations"), table.values("interceptions")
    seeds = table.seeds()
    fault = abnormal(table)  # scored: an abnormal end is a strategy's fault
    lone = np.zeros(table.size, dtype=np.int64)
    lone[rows] = identical
    out: dict[str, Any] = {}
    for name in [*sorted(set(arena_names)), "overall"]:
        chosen = rows if name == "overall" else rows[arena[rows] == arena_names.index(name)]
        cells: dict[str, dict[str, Any]] = defaultdict(dict)
        keys, members = groups([defender, attacker], chosen)
        for (d, a), group in zip(keys, members, strict=True):
            cells[defenders[d]][attackers[a]] = {
                "infiltrations": _stat(infiltrations[group], seeds[group]),
                "interceptions": _stat(interceptions[group], seeds[group]),
                # a match that stands for every seed's (identical) faulted on each of them
                "faults": int((fault[group] * np.maximum(1, lone[group])).sum()),
                "identical": int(lone[group[0]]) if len(group) == 1 else 0}
        out[name] = dict(cells)
    return out


def pair_table(matches: Matches) -> dict[str, Any]:
    """Mean infiltrations and interceptions per defender x attacker, per arena and overall
    (from ``collapse_identical`` matches: a cell of one pairing that never varied says so)."""
    table = scored(matches)
    identical = (np.array([m.get("identical", 0) for m in table.rows], dtype=np.int64)
                 if table.rows is not None else np.zeros(table.size, dtype=np.int64))
    return _pair_table(table, np.arange(table.size), identical)


def _faults(table: MatchTable, rows: np.ndarray, team: str) -> int:
    faults, fault = table.codes("at_fault")
    blamed = np.isin(fault[rows], [i for i, f in enumerate(faults) if f in (team, None)])
    return int((abnormal(table)[rows] & blamed).sum())


def leaderboards(matches: Matches) -> dict[str, list[dict[str, Any]]]:
    """Defenders ranked by infiltrations allowed, attackers by infiltrations achieved (as
    scored: see ``scored``)."""
    table = scored(matches)
    seeds = table.seeds()
    infiltrations, interceptions = table.values("infiltrations"), table.values("interceptions")
    attackers_in = infiltrations + interceptions + table.values("active")
    rate = interceptions / np.maximum(attackers_in, 1)
    boards: dict[str, list[dict[str, Any]]] = {"defenders": [], "attackers": []}
    for team in TEAMS:
        names, codes = table.codes(team)
        keys, members = groups([codes])
        for (label,), rows in zip(keys, members, strict=True):
            entry: dict[str, Any] = {"strategy": names[label], "matches": len(rows)}
            if team == "defender":
                entry["infiltrations_allowed"] = _stat(infiltrations[rows], seeds[rows])
                entry["interception_rate"] = _stat(rate[rows], seeds[rows])
            else:
                entry["infiltrations"] = _stat(infiltrations[rows], seeds[rows])
                entry["losses"] = _stat(interceptions[rows], seeds[rows])
            entry["faults"] = _faults(table, rows, team)
            boards[f"{team}s"].append(entry)
    boards["defenders"].sort(key=lambda e: (e["infiltrations_allowed"]["mean"],
                                            -e["interception_rate"]["mean"], e["strategy"]))
    boards["attackers"].sort(key=lambda e: (-e["infiltrations"]["mean"], e["losses"]["mean"],
                                            e["strategy"]))
    for board in boards.values():
        for rank, entry in enumerate(board, 1):
            entry["rank"] = rank
    return boards


def _outcomes(table: MatchTable, team: str) -> dict[str, Any]:
    """For ``team``: infiltrations as a (strategies, keys) array, NaN where a strategy did not
    play a key (arena, opponent, seed index), with each key's seed index."""
    other = "attacker" if team == "defender" else "defender"
    names, who = table.codes(team)
    seeds = table.seeds()
    seed_values, seed_code = sorted_ints(seeds)
    flat = (table.codes("arena")[1] * (int(table.codes(other)[1].max(initial=0)) + 1)
            + table.codes(other)[1]) * max(len(seed_values), 1) + seed_code
    distinct, where = first_code_order(flat)
    out = np.full((len(names), len(distinct)), np.nan)
    out[who, where] = table.values("infiltrations")
    key_seeds = np.empty(len(distinct), dtype=np.int64)
    key_seeds[where] = seeds
    return {"index": {n: i for i, n in enumerate(names)}, "table": out, "seeds": key_seeds}


def _paired(outcomes: dict[str, Any], first: str, second: str) -> dict[str, Any]:
    index, table = outcomes["index"], outcomes["table"]
    if first in index and second in index:
        diff = table[index[first]] - table[index[second]]
        both = ~np.isnan(diff)
        diff, seeds = diff[both], outcomes["seeds"][both]
    else:
        diff, seeds = np.zeros(0), np.zeros(0)
    mean, low, high = bootstrap_ci(diff, seeds)
    return {"mean": mean, "low": low, "high": high, "n": len(diff),
            "significant": bool(len(diff) and (low > 0 or high < 0))}


def paired_difference(matches: Matches, team: str, first: str,
                      second: str) -> dict[str, Any]:
    """Infiltrations of ``first`` minus those of ``second`` (two strategies of ``team``) over
    the matches both played against the same opponent, on the same arena and seed, with a
    95 % bootstrap interval over seeds; ``significant`` when the interval excludes 0."""
    return {"team": team, "first": first, "second": second,
            **_paired(_outcomes(scored(matches), team), first, second)}


def add_neighbour_differences(boards: dict[str, list[dict[str, Any]]],
                              matches: Matches) -> None:
    """Give each leaderboard entry but the last ``vs_next``: its paired difference in
    infiltrations to the entry ranked below it (``paired_difference``, every match)."""
    table = scored(matches)
    for team, board in (("defender", boards["defenders"]), ("attacker", boards["attackers"])):
        outcomes = _outcomes(table, team)
        for entry, below in pairwise(board):
            entry["vs_next"] = {"strategy": below["strategy"],
                                **_paired(outcomes, entry["strategy"], below["strategy"])}


def planning_times(matches: Matches,
                   sample: Iterable[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Per strategy variant: planning time per step (mean, median, p95, max) and, for LP
    planners, build and solve time per step and LP size.

    Matches carry their per-step figures (``planning``), or only each team's mean and largest
    planning time (``planning_mean_s_<team>``, ``planning_max_s_<team>``, as
    ``Store.summary_rows`` gives them); then the quantiles and LP figures come from
    ``sample``, matches that do carry them.
    """
    table = MatchTable.of(matches)
    per: dict[tuple[str, str], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    totals: dict[tuple[str, str], tuple[float, float, float]] = {}
    stepwise = table.rows is not None and any("planning" in m for m in table.rows)
    if stepwise:
        for m in table.rows or ():
            for team in TEAMS:
                for key, values in ((m.get("planning") or {}).get(team) or {}).items():
                    per[(team, m[team])][key].extend(values)
    elif table.size:
        totals = _planning_totals(table)
    for m in sample or ():
        for team in TEAMS:
            for key, values in (m["planning"].get(team) or {}).items():
                per[(team, m[team])][key].extend(values)
    return [_planning_row(team, label, per.get((team, label), {}), totals.get((team, label)))
            for team, label in sorted(set(per) | set(totals))]


def _planning_totals(table: MatchTable) -> dict[tuple[str, str], tuple[float, float, float]]:
    """Per (team, variant), from each match's mean and largest planning time: the seconds
    spent, the steps timed and the largest time of a step."""
    totals: dict[tuple[str, str], tuple[float, float, float]] = {}
    steps = table.values("steps")
    for team in TEAMS:
        names, codes = table.codes(team)
        mean = table.values(f"planning_mean_s_{team}")
        top = table.values(f"planning_max_s_{team}")
        timed = ~np.isnan(mean)
        k = len(names)
        total = np.bincount(codes[timed], weights=mean[timed] * steps[timed], minlength=k)
        count = np.bincount(codes[timed], weights=steps[timed], minlength=k)
        largest = np.zeros(k)
        np.maximum.at(largest, codes[timed], np.nan_to_num(top[timed]))
        present = np.bincount(codes[timed], minlength=k) > 0
        for i in np.flatnonzero(present):
            totals[(team, names[i])] = (float(total[i]), float(count[i]),
                                        float(largest[i]))
    return totals


def _planning_row(team: str, label: str, data: dict[str, list[float]],
                  total: tuple[float, float, float] | None) -> dict[str, Any]:
    """One variant's row of ``planning_times``: from its totals where the matches gave only
    those (quantiles from the sample's steps), else from its steps' times."""
    times = np.array(data.get("time", []))
    row: dict[str, Any] = {"team": team, "strategy": label}
    if total is not None:
        spent, steps_n, top_s = total
        row.update(steps=int(steps_n), sampled_steps=len(times))
        if steps_n:  # a variant that never finished a step has no times (shown as "-")
            row.update(mean_s=spent / steps_n, max_s=top_s)
        if len(times):
            row.update(median_s=float(np.median(times)),
                       p95_s=float(np.quantile(times, 0.95)))
    else:
        row["steps"] = len(times)
        if len(times):
            row.update(mean_s=float(times.mean()), median_s=float(np.median(times)),
                       p95_s=float(np.quantile(times, 0.95)), max_s=float(times.max()))
    for key in ("build_s", "solve_s", "variables", "constraints"):
        if (mean := _figure_mean(data.get(key, ()))) is not None:
            row[f"{key.removesuffix('_s')}_mean" + ("_s" if key.endswith("_s") else "")] = mean
    return row


def _figure_mean(values: Iterable[Any]) -> float | None:
    """The mean of a strategy's figures that are numbers a float holds (a figure is the
    strategy's word: 2 ** 2000 is a finite JSON number, left out with text and lists; 1e308,
    twice, is a float whose sum is not)."""
    kept = [float(v) for v in values if type(v) in (int, float) and abs(v) <= sys.float_info.max]
    # each term divided first: the sum of two figures near the largest float would overflow
    return math.fsum(v / len(kept) for v in kept) if kept else None


def summary(matches: Matches, sample: Iterable[dict[str, Any]] | None = None
            ) -> dict[str, Any]:
    """Everything above and the meta-game (``tournament.runs.metagame``), for one run. Pair tables
    count a pairing that played the same match on every seed once and say so (``identical``
    lists them); leaderboards, paired differences and the meta-game weigh every match alike
    (such a pairing adds nothing to the spread of intervals that resample seeds), so a
    leaderboard's ``vs_next`` is the difference of its means. ``sample``: see
    ``planning_times``."""
    everything = MatchTable.of(matches)
    statuses: dict[str, int] = {}
    if everything.size:
        names, codes = everything.codes("status")
        statuses = dict(zip(names, np.bincount(codes, minlength=len(names)).tolist(),
                            strict=True))
    table = scored(everything)
    rows, seeds = _once(table)
    pairing = _pairing(table)
    labels = [table.codes(k)[0] for k in ("arena", "defender", "attacker")]
    identical = [{"arena": labels[0][pairing[0][r]], "defender": labels[1][pairing[1][r]],
                  "attacker": labels[2][pairing[2][r]], "seeds": int(n)}
                 for r, n in zip(rows, seeds, strict=True) if n]
    boards = leaderboards(table)
    add_neighbour_differences(boards, table)
    return {"matches": table.size, "statuses": statuses,
            "pairs": _pair_table(table, rows, seeds), "leaderboards": boards,
            "metagame": metagame(table),
            "planning": planning_times(table, sample), "identical": identical}


def common_team(rows: list[dict[str, Any]], first: str, second: str,
                team: str | None, left_out: Collection[str] = ()) -> str:
    """The team both strategies play in the run (``team`` if given and true); ``left_out``:
    strategies whose stored matches were left out as played by other code."""
    for name in (first, second):
        if name in left_out and not any(name in (m["defender"], m["attacker"]) for m in rows):
            raise SpecError(
                f"compare: every stored match of {name!r} in the runs read was played by other "
                "code or settings than would play it now (its plugin edited?): give a run's "
                "name to compare it as that run stored it (`tournament runs` lists them), or "
                "play it again under a new name (`tournament run ... --name NEW`)")
    plays = {t: {m[t] for m in rows} for t in ("defender", "attacker")}
    both = [t for t in plays if first in plays[t] and second in plays[t]]
    if team is not None:
        if team not in both:
            raise SpecError(f"compare: {first!r} and {second!r} do not both play {team} in "
                            "the runs read")
        return team
    if not both:
        every = sorted(plays["defender"] | plays["attacker"])
        if not every:
            raise SpecError("compare: the runs read hold no match yet")
        for name in (first, second):
            if name not in every:
                raise SpecError(f"compare: {name!r} plays in no run read"
                                f"{did_you_mean(name, every)}; their strategies: "
                                f"{', '.join(every)}")
        raise SpecError(f"compare: {first!r} and {second!r} are not two strategies of one team "
                        f"in the runs read (their defenders: "
                        f"{', '.join(sorted(plays['defender']))}; their attackers: "
                        f"{', '.join(sorted(plays['attacker']))})")
    if len(both) > 1:
        raise SpecError(f"compare: {first!r} and {second!r} play both teams; give --team")
    return both[0]
