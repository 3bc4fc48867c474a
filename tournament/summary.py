"""What a tournament's stored matches say: pair tables, leaderboards, planning times, with
95 % bootstrap confidence intervals over seeds."""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Iterable
from itertools import pairwise
from operator import itemgetter
from typing import Any

import numpy as np

from tournament.metagame import metagame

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


def _stat(rows: list[dict[str, Any]], key: str) -> dict[str, float]:
    mean, low, high = bootstrap_ci(np.array([r[key] for r in rows]),
                                   np.array([r["seed_index"] for r in rows]))
    return {"mean": mean, "low": low, "high": high, "n": len(rows)}


def _fingerprint(m: dict[str, Any]) -> Any:
    """What a match's play produced (planning times left out): equal for identical matches."""
    if "fingerprint" in m:  # computed by the store
        return m["fingerprint"]
    outcome = {k: v for k, v in m.get("outcome", {}).items() if not k.startswith("planning")}
    return json.dumps([m["status"], m["steps"], m["infiltrations"], m["interceptions"],
                       outcome], sort_keys=True)


def collapse_identical(matches: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """The matches with each pairing (arena, defender, attacker) that played the same match
    on every seed kept once, marked ``identical`` with the number of seeds: a deterministic
    pairing on fixed starts is one observation, however many seeds replay it."""
    out = []
    for group in _group(list(matches), ("arena", "defender", "attacker")).values():
        if len(group) > 1 and len({_fingerprint(m) for m in group}) == 1:
            out.append({**group[0], "identical": len(group)})
        else:
            out.extend(group)
    return out


def pair_table(matches: Iterable[dict[str, Any]]) -> dict[str, Any]:
    """Mean infiltrations and interceptions per defender x attacker, per arena and overall
    (from ``collapse_identical`` matches: a cell of one pairing that never varied says so)."""
    matches = list(matches)
    arenas = sorted({m["arena"] for m in matches})
    out: dict[str, Any] = {}
    for arena in [*arenas, "overall"]:
        rows = [m for m in matches if arena == "overall" or m["arena"] == arena]
        cells: dict[str, dict[str, Any]] = defaultdict(dict)
        for (d, a), group in _group(rows, ("defender", "attacker")).items():
            cells[d][a] = {"infiltrations": _stat(group, "infiltrations"),
                           "interceptions": _stat(group, "interceptions"),
                           "errors": sum(m["status"] != "normal" for m in group),
                           "identical": group[0].get("identical", 0) if len(group) == 1
                           else 0}
        out[arena] = dict(cells)
    return out


def _group(rows: list[dict[str, Any]], keys: tuple[str, ...]) -> dict[Any, list]:
    groups: dict[Any, list] = defaultdict(list)
    get = itemgetter(*keys)
    if len(keys) == 1:
        for r in rows:
            groups[(get(r),)].append(r)
    else:
        for r in rows:
            groups[get(r)].append(r)
    return dict(groups)


def _errors(rows: list[dict[str, Any]], team: str) -> int:
    return sum(r["status"] != "normal" and r["at_fault"] in (team, None) for r in rows)


def leaderboards(matches: Iterable[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Defenders ranked by infiltrations allowed, attackers by infiltrations achieved."""
    matches = list(matches)
    defenders = []
    for (label,), rows in _group(matches, ("defender",)).items():
        attackers = np.array([r["infiltrations"] + r["interceptions"] + r["active"]
                              for r in rows], dtype=np.float64)
        rate = np.divide([r["interceptions"] for r in rows], np.maximum(attackers, 1))
        for r, x in zip(rows, rate, strict=True):
            r["_rate"] = float(x)
        defenders.append({"strategy": label, "matches": len(rows),
                          "infiltrations_allowed": _stat(rows, "infiltrations"),
                          "interception_rate": _stat(rows, "_rate"),
                          "errors": _errors(rows, "defender")})
    defenders.sort(key=lambda e: (e["infiltrations_allowed"]["mean"],
                                  -e["interception_rate"]["mean"], e["strategy"]))
    attackers = []
    for (label,), rows in _group(matches, ("attacker",)).items():
        attackers.append({"strategy": label, "matches": len(rows),
                          "infiltrations": _stat(rows, "infiltrations"),
                          "losses": _stat(rows, "interceptions"),
                          "errors": _errors(rows, "attacker")})
    attackers.sort(key=lambda e: (-e["infiltrations"]["mean"], e["losses"]["mean"],
                                  e["strategy"]))
    for r in matches:
        r.pop("_rate", None)
    for rank, entry in enumerate(defenders, 1):
        entry["rank"] = rank
    for rank, entry in enumerate(attackers, 1):
        entry["rank"] = rank
    return {"defenders": defenders, "attackers": attackers}


def _outcomes(matches: Iterable[dict[str, Any]], team: str) -> dict[str, Any]:
    """For ``team``: infiltrations as a (strategies, keys) array, NaN where a strategy did not
    play a key (arena, opponent, seed index), with each key's seed index."""
    other = "attacker" if team == "defender" else "defender"
    rows = list(matches)
    names: dict[str, int] = {}
    keys: dict[tuple, int] = {}
    who = np.array([names.setdefault(m[team], len(names)) for m in rows], dtype=np.int64)
    where = np.array([keys.setdefault((m["arena"], m[other], m["seed_index"]), len(keys))
                      for m in rows], dtype=np.int64)
    table = np.full((len(names), len(keys)), np.nan)
    table[who, where] = [m["infiltrations"] for m in rows]
    seeds = np.array([k[2] for k in keys], dtype=np.int64)
    return {"index": names, "table": table, "seeds": seeds}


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


def paired_difference(matches: Iterable[dict[str, Any]], team: str, first: str,
                      second: str) -> dict[str, Any]:
    """Infiltrations of ``first`` minus those of ``second`` (two strategies of ``team``) over
    the matches both played against the same opponent, on the same arena and seed, with a
    95 % bootstrap interval over seeds; ``significant`` when the interval excludes 0."""
    return {"team": team, "first": first, "second": second,
            **_paired(_outcomes(matches, team), first, second)}


def add_neighbour_differences(boards: dict[str, list[dict[str, Any]]],
                              matches: Iterable[dict[str, Any]]) -> None:
    """Give each leaderboard entry but the last ``vs_next``: its paired difference in
    infiltrations to the entry ranked below it (``paired_difference``, every match)."""
    matches = list(matches)
    for team, board in (("defender", boards["defenders"]), ("attacker", boards["attackers"])):
        outcomes = _outcomes(matches, team)
        for entry, below in pairwise(board):
            entry["vs_next"] = {"strategy": below["strategy"],
                                **_paired(outcomes, entry["strategy"], below["strategy"])}


def planning_times(matches: Iterable[dict[str, Any]],
                   sample: Iterable[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """Per strategy variant: planning time per step (mean, median, p95, max) and, for LP
    planners, build and solve time per step and LP size.

    Matches carry their per-step figures (``planning``), or only each team's mean and largest
    planning time (``planning_mean_s_<team>``, ``planning_max_s_<team>``, as
    ``Store.summary_rows`` gives them); then the quantiles and LP figures come from
    ``sample``, matches that do carry them.
    """
    per: dict[tuple[str, str], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    totals: dict[tuple[str, str], list[float]] = defaultdict(lambda: [0.0, 0.0, 0.0])
    for m in matches:
        for team in ("defender", "attacker"):
            if "planning" not in m:
                mean, top = m[f"planning_mean_s_{team}"], m[f"planning_max_s_{team}"]
                if mean is not None:
                    t = totals[(team, m[team])]
                    t[0] += mean * m["steps"]
                    t[1] += m["steps"]
                    t[2] = max(t[2], top)
                continue
            entry = m["planning"].get(team)
            if not entry:
                continue
            bucket = per[(team, m[team])]
            for key, values in entry.items():
                bucket[key].extend(values)
    for m in sample or ():
        for team in ("defender", "attacker"):
            for key, values in (m["planning"].get(team) or {}).items():
                per[(team, m[team])][key].extend(values)
    out = []
    for team, label in sorted(set(per) | set(totals)):
        data = per.get((team, label), {})
        times = np.array(data.get("time", []))
        row: dict[str, Any] = {"team": team, "strategy": label}
        if (team, label) in totals:
            total, steps, top = totals[(team, label)]
            row.update(steps=int(steps), mean_s=total / steps if steps else float("nan"),
                       max_s=top, sampled_steps=len(times))
            if len(times):
                row.update(median_s=float(np.median(times)),
                           p95_s=float(np.quantile(times, 0.95)))
        else:
            row["steps"] = len(times)
            if len(times):
                row.update(mean_s=float(times.mean()), median_s=float(np.median(times)),
                           p95_s=float(np.quantile(times, 0.95)), max_s=float(times.max()))
        for key in ("build_s", "solve_s", "variables", "constraints"):
            if data.get(key):
                row[f"{key.removesuffix('_s')}_mean" + ("_s" if key.endswith("_s") else "")] = (
                    float(np.mean(data[key])))
        out.append(row)
    return out


def summary(matches: Iterable[dict[str, Any]],
            sample: Iterable[dict[str, Any]] | None = None) -> dict[str, Any]:
    """Everything above and the meta-game (``tournament.metagame``), for one run. Pair tables
    count a pairing that played the same match on every seed once and say so (``identical``
    lists them); leaderboards, paired differences and the meta-game weigh every match alike
    (such a pairing adds nothing to the spread of intervals that resample seeds), so a
    leaderboard's ``vs_next`` is the difference of its means. ``sample``: see
    ``planning_times``."""
    matches = list(matches)
    statuses: dict[str, int] = defaultdict(int)
    for m in matches:
        statuses[m["status"]] += 1
    once = collapse_identical(matches)
    identical = [{"arena": m["arena"], "defender": m["defender"], "attacker": m["attacker"],
                  "seeds": m["identical"]} for m in once if m.get("identical")]
    boards = leaderboards(matches)
    add_neighbour_differences(boards, matches)
    return {"matches": len(matches), "statuses": dict(statuses),
            "pairs": pair_table(once), "leaderboards": boards,
            "metagame": metagame(matches),
            "planning": planning_times(matches, sample), "identical": identical}


SUMMARY_VERSION = 3
"""Bumped whenever ``summary`` changes what it computes, so saved summaries are not reused."""


def run_summary(store: Any, run_id: int) -> dict[str, Any]:
    """``summary`` of a stored run, read the light way (memory and time grow with the matches'
    scalar columns; per-step figures are read from at most ``PLANNING_SAMPLE`` matches), and
    kept in the store (``Store.save_summary``) for the next call until the run's matches
    change."""
    key = [*store.summary_key(run_id), SUMMARY_VERSION]
    saved = store.cached_summary(run_id, key)
    if saved is not None:
        return saved
    data = summary(store.summary_rows(run_id), store.planning_sample(run_id, PLANNING_SAMPLE))
    store.save_summary(run_id, key, data)
    return data
