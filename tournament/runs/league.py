"""A league: rank a population of defenders and attackers too large to play in full.

The league plays the matches that decide the ranking, not all of them, in the spirit of
ResponseGraphUCB (Rowland et al., "Multiagent Evaluation under Incomplete Information",
NeurIPS 2019) and of racing: from what it has measured it chooses which pairings and seeds
to play next, in batches, until the ranking it is asked to settle is settled with the stated
confidence or the budget of matches is spent.

What it measures, per pairing (defender, attacker): the number of matches played and the sum
of their infiltrations (sufficient statistics, and one bit per sample: memory stays flat in
the number of matches stored), over the pairing's samples, every (arena, seed index) of the
configuration taken in one order for all pairings, drawn for the league's run from a secret
kept in its database (``Store.league_secret``; ``LeagueOptions.order_seed`` fixes it), so that
pairings are compared on the same seeds (common random numbers) and a pairing played on every
sample is known exactly, as the full round robin knows it. What it is uncertain of is the
round robin's mean of each pairing: its measured matches are known, its others are drawn
(beta-binomial: each attacker of a match gets in with a chance from an additive model,
pairing plus how hard the seed is for the attacker and for the defender against the
opponents that measured it, fitted by backfitting; each draw has its own seed effects, so
pairings that share an unmeasured seed err together, and its own error of the model for
each strategy, shared over its unmeasured pairings, as large as the model has shown on
held-out pairings), so a pairing that let no attacker in so far is not taken for one that
never will.

What it settles (``targets``), each judged on ``draws`` payoff matrices drawn from that
uncertainty: ``nash``, each strategy's membership of the support of the meta-game's Nash
equilibrium (``tournament.runs.metagame.nash``); ``top``, each strategy's membership of its team's
top ``top`` of the leaderboard (mean infiltrations over every opponent); ``alpharank``, of the
top ``top`` by alpha-rank mass. A strategy is settled when it is in (or out) in at least
``confidence`` of the draws; the ranking is, when every strategy is and the whole answer holds
in at least that share of the draws. After a first pass (probe opponents, then every
class pairing once), each batch measures in full the pairings between the strategies that
may be in the Nash support (the equilibrium rests on them), then the heavy pairings a place
may not settle without (``_thin``, ``_top_cells``), then the pairings whose next matches
remove the largest share of the variance of the open places' statistics (a strategy's
deviation gain at the point estimate's equilibrium, its leaderboard score).

Every match is an ordinary stored match of the league's run: a match the database holds under
the same identity is reused, and any run or league reuses the league's.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tournament.choices import LEAGUE_TARGETS, status_kind
from tournament.errors import SpecError, TournamentError
from tournament.runs.config import TournamentConfig
from tournament.runs.match_table import play_fingerprint
from tournament.runs.metagame import alpha_rank, best_responses, largest_equilibrium, nash
from tournament.runs.pool import default_match_timeout, run_pool, run_serial
from tournament.runs.runner import (
    DASK_MISSING,
    changed_pairings,
    check_config,
    config_identities,
    identified_task,
    local_cluster,
    open_run,
    resolve_arena,
    restamp,
    run_dask,
    stamp_before,
    task_key,
)
from tournament.runs.store import Run, Store
from tournament.runs.writes import MatchWriter, claimed

TARGETS = LEAGUE_TARGETS
"""What a league can settle."""
DEFAULT_TARGETS = ("nash", "top")
PRIOR_TRIALS = 2.0
"""Attacker-trials the prior of a pairing's chance (from its defender's and attacker's
effects) weighs as."""
SEED_ROUNDS = 4
LOGIT_ROUNDS = 8
"""Newton rounds of ``_logit_prior``."""
LOGIT_SHRINK = 0.5
"""Attacker-trials of information each strategy's logit effect is shrunk towards 0 by."""
"""Backfitting rounds of ``Stats._seed_model``."""
SEED_PRIOR = 1.0
"""Pairings a seed's excess (``Stats.seed_shift``) is shrunk towards 0 by."""
PRIOR_FLOOR = 0.02
"""Least (and 1 - most) prior chance an attacker gets in: no pairing is taken for sure
before it is measured."""
RECHECK = 0.05
"""The weight a settled place keeps in the schedule (an open one's is up to 1)."""
LOOKAHEAD = 16
"""Most matches one pairing gets in a batch."""
TWIN_PROVISIONAL = 4
"""Matches two strategies must have played alike (and none otherwise) to be taken as one."""
TWIN_MATCHES = 12
"""Matches, on at least ``TWIN_SAMPLES`` samples, that confirm two strategies play alike (the
league plays them before it stops counting the second)."""
TWIN_SAMPLES = 3
TWIN_CHECK = 1
"""Samples on which every member of a class of strategies taken as one is checked against
every opponent class (``twin_checks``) before the league assesses (the classes the answer
rests on, ``heavy_classes``, again before it stops: ``TWIN_HEAVY``)."""
TWIN_HEAVY = 1
"""Samples on which the members of the classes the answer rests on (``heavy_classes``) are
checked against every opponent class before the league stops: with ``TWIN_CHECK``'s
count, the first pass's samples, so only a class formed or regrouped since (a new first
member) adds matches; a second sample each cost 6 points of the round robin on each
test bed, and the answer at the stop was as right without it."""
PROBES = 8
"""Opponents every strategy meets first (on sample 0), to find the strategies that play
alike."""
MODEL_SHARE = 1.0
"""Share of the model's measured error variance (``Stats.model_error``) each strategy's
unmeasured pairings share (0: each pairing errs on its own, as before; 1: the whole error
is shared over the strategy's pairings: it does not average away)."""
MODEL_HELD_OUT = 20
"""Held-out pairings ``Stats.model_error`` needs before it trusts its estimate."""
MODEL_ERROR_PRIOR = 1.0
"""The model's error (logit scale) taken before it can be measured."""
ALPHARANK_DRAWS = 8
"""Most draws alpha-rank is solved on per assessment (a solve is dense in profiles)."""


@dataclass(frozen=True)
class LeagueOptions:
    """How a league plays: its budget, batches and what it settles with what confidence."""

    budget: int | None = None
    """Matches the league may use (played or reused); None: as many as the full round
    robin."""
    batch: int = 256
    """Matches chosen at a time (between two assessments)."""
    targets: tuple[str, ...] = DEFAULT_TARGETS
    top: int = 5
    weight_tolerance: float = 0.0
    """``nash``: a strategy's place is settled only with its equilibrium weight within this
    of the point estimate's in the share of draws (0: its support membership alone)."""
    resolution: float = 0.0
    """Infiltrations per match below which two results are not told apart: ``top``, a
    strategy within this of the K-th score is tied with it (in or out of the top K are both
    right); ``nash``, a strategy whose payoff against the other team's equilibrium is within
    this of the value counts as in the support (0: exactly; see ``best_responses``)."""
    confidence: float = 0.95
    draws: int = 64
    seed: int = 0
    """Seed of the draws and of the first pass's order (not of any match)."""
    order_seed: int | None = None
    """Seed of the order in which the league measures a pairing's samples (which arena and
    seed index is its first, second, ...); None: a secret the league keeps with its run, so
    that a strategy that can tell its seed index cannot know which it is measured on first."""

    def check(self) -> None:
        """Refuse options that cannot work, naming the option."""
        if self.budget is not None and self.budget < 1:
            raise SpecError(f"budget: must be at least 1 match, not {self.budget}")
        if self.batch < 1:
            raise SpecError(f"batch: must be at least 1 match, not {self.batch}")
        if not self.targets or any(t not in TARGETS for t in self.targets):
            raise SpecError(f"target: must be among {', '.join(TARGETS)}, not "
                            f"{', '.join(self.targets) or 'none'}")
        if not 0.5 < self.confidence < 1.0:
            raise SpecError(f"confidence: must be above 0.5 and below 1, not {self.confidence}")
        if not 0.0 <= self.weight_tolerance < 1.0:
            raise SpecError(f"weight tolerance: must be from 0 to below 1, not "
                            f"{self.weight_tolerance}")
        if not 0.0 <= self.resolution < 1.0:
            raise SpecError(f"resolution: must be from 0 to below 1, not {self.resolution}")
        if self.top < 1:
            raise SpecError(f"top: must be at least 1, not {self.top}")
        if self.draws < 4:
            raise SpecError(f"draws: must be at least 4, not {self.draws}")


class Stats:
    """Per pairing: matches measured and the sum of their infiltrations, and per pairing and
    sample (an (arena, seed index) pair of ``samples``) whether it is measured, its
    infiltrations and its play fingerprint."""

    def __init__(self, n_defenders: int, n_attackers: int, samples: int, top_value: float
                 ) -> None:
        shape = (n_defenders, n_attackers)
        self.n = np.zeros(shape, dtype=np.int64)
        self.s1 = np.zeros(shape)
        self.played = np.zeros((*shape, samples), dtype=bool)
        self.value = np.zeros((*shape, samples), dtype=np.float32)
        self.fingerprint = np.zeros((*shape, samples), dtype=np.int32)
        """A 32-bit fold of each measured match's play fingerprint (0: not known): two
        strategies whose matches against the same opponent on the same sample have equal
        fingerprints played them alike."""
        self.by_attacker = np.zeros((n_attackers, samples))
        """Per attacker and sample, the infiltrations of its measured matches (summed over
        defenders): with ``played``, what shows how hard a seed is for it."""
        self.by_defender = np.zeros((n_defenders, samples))
        self.samples = samples
        self.top_value = float(top_value)
        """The largest payoff of a match (the most attackers of an arena)."""

    def add(self, d: int, a: int, sample: int, value: float,
            fingerprint: int | None = None) -> None:
        """One match's infiltrations and play fingerprint (a sample measured twice counts
        once)."""
        if self.played[d, a, sample]:
            return
        self.played[d, a, sample] = True
        self.value[d, a, sample] = value
        if fingerprint is not None:
            self.fingerprint[d, a, sample] = _fold(fingerprint)
        self.n[d, a] += 1
        self.s1[d, a] += value
        self.by_attacker[a, sample] += value
        self.by_defender[d, sample] += value

    def pooled(self, twins: Twins) -> Stats:
        """The statistics of the game between the twins' classes: a class pairing's sample
        is measured when any of its members' pairings measured it (they play alike)."""
        cls_d, cls_a = twins.defenders, twins.attackers
        out = Stats(int(cls_d.max()) + 1, int(cls_a.max()) + 1, self.samples, self.top_value)
        if out.n.shape == self.n.shape:
            for name in ("n", "s1", "played", "value", "fingerprint", "by_attacker",
                         "by_defender"):
                setattr(out, name, getattr(self, name).copy())
            return out
        d, a, s = np.nonzero(self.played)
        cd, ca = cls_d[d], cls_a[a]
        out.played[cd, ca, s] = True
        out.value[cd, ca, s] = self.value[d, a, s]
        out.fingerprint[cd, ca, s] = self.fingerprint[d, a, s]
        out.n = out.played.sum(axis=2)
        out.s1 = out.value.sum(axis=2, dtype=np.float64)
        out.by_attacker = out.value.sum(axis=0, dtype=np.float64)
        out.by_defender = out.value.sum(axis=1, dtype=np.float64)
        return out

    @property
    def used(self) -> int:
        """Matches measured."""
        return int(self.n.sum())

    def next_samples(self, d: int, a: int, count: int) -> list[int]:
        """The pairing's first ``count`` samples not measured yet."""
        return np.flatnonzero(~self.played[d, a])[:count].tolist()

    def _prior(self) -> np.ndarray:
        """Each pairing's chance before it is measured: its defender's and attacker's
        effects, fitted on the pairings measured."""
        return np.clip(_logit_prior(self.s1, self.n * self.top_value), PRIOR_FLOOR,
                       1 - PRIOR_FLOOR)

    def model_error(self) -> float:
        """The spread (logit scale) of the model's error of an unmeasured pairing, as it
        has proven on measured ones: the model fitted on half the measured pairings (a
        checkerboard of them) predicts the other half, and back; the squared residuals
        beyond each pairing's own noise (estimated from its matches), over the squared
        slopes of the logit (a method-of-moments estimate). With fewer than
        ``MODEL_HELD_OUT`` pairings measured on 2 matches or more: ``MODEL_ERROR_PRIOR``."""
        d, a = np.indices(self.n.shape)
        trials = self.n * self.top_value
        rate = self.s1 / np.maximum(trials, 1)
        fold = (d + a) % 2 == 0
        excess, slope2, count = 0.0, 0.0, 0
        for held in (fold, ~fold):
            fit = np.where(held, 0, trials)
            p = np.clip(_logit_prior(np.where(held, 0, self.s1), fit), PRIOR_FLOOR,
                        1 - PRIOR_FLOOR)
            use = held & (trials >= 2)
            t, r, q = trials[use], rate[use], p[use]
            excess += float(((r - q) ** 2 - r * (1 - r) / (t - 1)).sum())
            slope2 += float(((q * (1 - q)) ** 2).sum())
            count += int(use.sum())
        if count < MODEL_HELD_OUT:
            return MODEL_ERROR_PRIOR
        return float(np.sqrt(max(excess, 0.0) / max(slope2, 1e-12)))

    def _model_shift(self, prior: np.ndarray, rng: np.random.Generator, count: int
                     ) -> np.ndarray:
        """Per draw, each pairing's error of ``prior``: a defender's and an attacker's
        error shared over all their pairings (``MODEL_SHARE`` of ``model_error``'s
        variance each), on the logit scale, weighted by the prior's share of the pairing's
        estimate (1 unmeasured, falling as its samples are measured)."""
        sd = self.model_error() * np.sqrt(MODEL_SHARE)
        if sd == 0.0 or MODEL_SHARE == 0.0:
            return np.zeros((count, *prior.shape))
        k = PRIOR_TRIALS / self.top_value
        share = k / (self.n + k)
        logit = np.log(prior / (1 - prior))
        error = (sd * rng.standard_normal((count, prior.shape[0], 1))
                 + sd * rng.standard_normal((count, 1, prior.shape[1])))
        return share * (1 / (1 + np.exp(-(logit + error))) - prior)

    def _model_sd(self, extra: np.ndarray) -> np.ndarray:
        """Per pairing and count of ``extra`` matches (a trailing axis): the standard
        deviation of the pairing's mean from the model's shared error (``_model_shift``,
        to first order), as if each pairing erred alone."""
        prior = self._prior()
        sd = self.model_error() * np.sqrt(2 * MODEL_SHARE)
        n = np.minimum(self.n[..., None] + extra, self.samples)
        k = PRIOR_TRIALS / self.top_value
        slope = (prior * (1 - prior))[..., None]
        return (self.top_value * (self.samples - n) * k / (n + k) * slope * sd
                / self.samples)

    def _posterior(self, extra: np.ndarray | int = 0) -> tuple[np.ndarray, ...]:
        """Each pairing's beta posterior (alpha, beta) of an attacker's chance to get in,
        and the attacker-trials left to measure; with ``extra`` more matches measured at the
        posterior's rate (``extra`` broadcasts over a trailing axis)."""
        units = self.top_value
        n = self.n.astype(np.float64)
        prior = self._prior()
        alpha = PRIOR_TRIALS * prior + self.s1
        beta = PRIOR_TRIALS * (1 - prior) + units * n - self.s1
        if np.ndim(extra):
            rate = (alpha / (alpha + beta))[..., None]
            more = np.minimum(extra, (self.samples - self.n)[..., None]) * units
            alpha, beta = alpha[..., None] + more * rate, beta[..., None] + more * (1 - rate)
            n = n[..., None] + more / units
        return alpha, beta, units * (self.samples - n)

    def _seed_model(self, prior: np.ndarray) -> tuple[np.ndarray, ...]:
        """An additive model of an attacker's chance to get in, fitted by backfitting on the
        measured samples: pairing + seed-for-the-attacker + seed-for-the-defender (common
        random numbers make a seed hard or easy for a strategy against every opponent), each
        shrunk (the pairing towards ``prior`` by ``PRIOR_TRIALS`` attackers, a seed's effects
        towards 0 by ``SEED_PRIOR`` pairings). Returns the pairing effects, each seed effect
        with its spread, and the share of each pairing's samples it has not measured."""
        measured = self.played.astype(np.float64)
        y_a, y_d, y = self.by_attacker / self.top_value, self.by_defender / self.top_value, \
            self.s1 / self.top_value
        count_a, count_d = measured.sum(axis=0), measured.sum(axis=1)
        k = PRIOR_TRIALS / self.top_value
        seed_a, seed_d = np.zeros_like(y_a), np.zeros_like(y_d)
        for _ in range(SEED_ROUNDS):
            seen = (np.einsum("das,as->da", measured, seed_a)
                    + np.einsum("das,ds->da", measured, seed_d))
            pairing = (y - seen + k * prior) / (self.n + k)
            seed_a = (y_a - np.einsum("das,da->as", measured, pairing)
                      - np.einsum("das,ds->as", measured, seed_d)) / (count_a + SEED_PRIOR)
            seed_d = (y_d - np.einsum("das,da->ds", measured, pairing)
                      - np.einsum("das,as->ds", measured, seed_a)) / (count_d + SEED_PRIOR)
        out = [pairing]
        for effect, count in ((seed_a, count_a), (seed_d, count_d)):
            solid = count >= 3
            spread = float(effect[solid].var()) if solid.sum() > 1 else 0.05
            out += [effect, np.sqrt(max(spread, 1e-3) * SEED_PRIOR / (count + SEED_PRIOR))]
        left = 1.0 - measured
        return (*out, left / np.maximum(left.sum(axis=2, keepdims=True), 1.0))

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """Each pairing's expected mean over all its samples (the round robin's mean: exact
        once every sample is measured) and the standard deviation of that mean."""
        alpha, beta, left = self._posterior()
        pairing, seed_a, _, seed_d, _, share = self._seed_model(self._prior())
        shift = (np.einsum("das,as->da", share, seed_a)
                 + np.einsum("das,ds->da", share, seed_d))
        chance = np.clip(pairing + shift, 0.0, 1.0)
        return ((self.s1 + left * chance) / self.samples,
                _beta_binomial_sd(alpha, beta, left) / self.samples)

    def se_after(self, extra: np.ndarray) -> np.ndarray:
        """The standard deviation each pairing's mean would have with ``extra`` more
        matches (a trailing axis)."""
        return np.sqrt((_beta_binomial_sd(*self._posterior(extra)) / self.samples) ** 2
                       + self._model_sd(extra) ** 2)

    def draw(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` payoff matrices drawn from the posterior: each pairing's matches not
        measured yet drawn (beta-binomial), its measured ones as they are."""
        alpha, beta, left = self._posterior()
        prior = self._prior()
        pairing, seed_a, spread_a, seed_d, spread_d, share = self._seed_model(prior)
        # each draw its own seed effects: the pairings sharing a seed err together
        seeds_a = seed_a + spread_a * rng.standard_normal((count, *seed_a.shape))
        seeds_d = seed_d + spread_d * rng.standard_normal((count, *seed_d.shape))
        shift = (np.einsum("das,nas->nda", share, seeds_a)
                 + np.einsum("das,nds->nda", share, seeds_d))
        spread = rng.beta(alpha, beta, size=(count, *alpha.shape)) - alpha / (alpha + beta)
        chance = np.clip(pairing + spread + shift + self._model_shift(prior, rng, count),
                         0.0, 1.0)
        rest = rng.binomial(np.round(left).astype(np.int64), chance)
        return (self.s1 + rest) / self.samples


def _beta_binomial_sd(alpha: np.ndarray, beta: np.ndarray, trials: np.ndarray) -> np.ndarray:
    total = alpha + beta
    return np.sqrt(trials * alpha * beta * (total + trials) / (total ** 2 * (total + 1)))


def _logit_prior(successes: np.ndarray, trials: np.ndarray) -> np.ndarray:
    """A prediction of every pairing's chance from its defender's and attacker's effects on
    the logit scale (a strong defender holds every attacker near 0, where attackers differ
    little; a weak one lets their differences show), fitted by Newton steps on the
    attackers' trials measured, each effect shrunk towards 0."""
    if not trials.any():
        return np.full(trials.shape, 0.5)
    rate = (successes.sum() + 0.5) / (trials.sum() + 1.0)
    grand = float(np.log(rate / (1 - rate)))
    rows, cols = np.zeros(trials.shape[0]), np.zeros(trials.shape[1])
    for _ in range(LOGIT_ROUNDS):
        for axis in (1, 0):
            chance = 1 / (1 + np.exp(-(grand + rows[:, None] + cols[None, :])))
            slope = (successes - trials * chance).sum(axis=axis)
            curve = (trials * chance * (1 - chance)).sum(axis=axis)
            effect = rows if axis == 1 else cols
            effect += (slope - LOGIT_SHRINK * effect) / (curve + LOGIT_SHRINK)
            np.clip(effect, -8, 8, out=effect)
    return 1 / (1 + np.exp(-(grand + rows[:, None] + cols[None, :])))


def _fold(fingerprint: int) -> int:
    """A signed 64-bit fingerprint folded into a non-zero signed 32-bit one."""
    folded = ((fingerprint >> 32) ^ fingerprint) & 0xFFFFFFFF
    folded = folded - (1 << 32) if folded >= 1 << 31 else folded
    return folded or 1


# -- strategies that play alike --------------------------------------------------------------


@dataclass
class Twins:
    """Strategies that played alike: per team, each strategy's class (numbered in the order
    of their first members), and per strategy the matches and samples on which it was
    compared with its class's first member."""

    defenders: np.ndarray
    attackers: np.ndarray
    evidence: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    """Per team: for each strategy, the matches it and its class's first member both played
    against the same opponent on the same sample (all with equal fingerprints), and the
    samples those cover (0 for a first member)."""

    @classmethod
    def none(cls, n_defenders: int, n_attackers: int) -> Twins:
        """Every strategy its own class."""
        zeros = (np.zeros(n_defenders, dtype=np.int64), np.zeros(n_defenders, dtype=np.int64))
        return cls(np.arange(n_defenders), np.arange(n_attackers),
                   {"defenders": zeros, "attackers": (np.zeros(n_attackers, dtype=np.int64),
                                                      np.zeros(n_attackers, dtype=np.int64))})

    def confirmed(self, team: str) -> np.ndarray:
        """Per strategy of ``team``: whether its class membership rests on enough matches
        (``TWIN_MATCHES`` on ``TWIN_SAMPLES`` samples); a first member always."""
        classes = self.defenders if team == "defenders" else self.attackers
        first = _first_members(classes)
        matches, samples = self.evidence[team]
        alone = np.bincount(classes)[classes] == 1
        return (np.isin(np.arange(len(classes)), first) | alone
                | ((matches >= TWIN_MATCHES) & (samples >= TWIN_SAMPLES)))

    def members(self, team: str) -> list[np.ndarray]:
        """Each class's strategies (indices), in class order."""
        classes = self.defenders if team == "defenders" else self.attackers
        order = np.argsort(classes, kind="stable")
        return np.split(order, np.flatnonzero(np.diff(classes[order])) + 1)


def _first_members(classes: np.ndarray) -> np.ndarray:
    return np.unique(classes, return_index=True)[1]


def _play_classes(played: np.ndarray, fingerprint: np.ndarray,
                  owners: Sequence[Any] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Classes of the strategies along the first axis of (strategies, opponents, samples):
    a strategy joins the first class each of whose members played every match they both
    played (same opponent, same sample) with the same fingerprint, on at least
    ``TWIN_PROVISIONAL`` such matches, and (``owners``) whose code comes from the same
    plugins as its own. Returns the classes and each strategy's evidence against its
    class's first member (matches, samples)."""
    n, _, samples = played.shape
    known = (played & (fingerprint != 0)).reshape(n, -1)
    flat = fingerprint.reshape(n, -1)
    classes = np.full(n, -1, dtype=np.int64)
    matches, spans = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    groups: list[list[int]] = []
    for i in range(n):
        for k, group in enumerate(groups):
            if owners is not None and owners[group[0]] != owners[i]:
                continue  # one plugin's copy of another's play: never the other's row
            both = known[group] & known[i]
            count = both.sum(axis=1)
            if count.min() < TWIN_PROVISIONAL or (both & (flat[group] != flat[i])).any():
                continue
            classes[i] = k
            group.append(i)
            matches[i] = count[0]
            spans[i] = both[0].reshape(-1, samples).any(axis=0).sum()
            break
        else:
            classes[i] = len(groups)
            groups.append([i])
    return classes, matches, spans


def find_twins(stats: Stats, owners: dict[str, Sequence[Any]] | None = None) -> Twins:
    """The classes of strategies that played alike on every match measured of both
    (``owners``: per team, each strategy's plugins, ``code_owners``: only strategies of the
    same plugins' code are one)."""
    owners = owners or {}
    cls_d, m_d, s_d = _play_classes(stats.played, stats.fingerprint, owners.get("defenders"))
    cls_a, m_a, s_a = _play_classes(stats.played.transpose(1, 0, 2),
                                    stats.fingerprint.transpose(1, 0, 2),
                                    owners.get("attackers"))
    return Twins(cls_d, cls_a, {"defenders": (m_d, s_d), "attackers": (m_a, s_a)})


# -- what the ranking is ---------------------------------------------------------------------


def ranking(payoff: np.ndarray, top: int, targets: Sequence[str] = TARGETS,
            resolution: float = 0.0) -> dict[str, Any]:
    """The answer a payoff matrix (defenders x attackers, mean infiltrations) gives: each
    team's Nash mixture and the strategies in the support of some equilibrium (to within
    ``resolution``: ``best_responses``), each team's top ``top`` of the leaderboard (a tie
    at the ``top``-th place in whole), and (if asked) of alpha-rank."""

    out: dict[str, Any] = {}
    if "nash" in targets:
        value, x, y = nash(payoff)
        in_d, in_a = best_responses(payoff, resolution, value)
        largest = largest_equilibrium(payoff, value)
        out["nash"] = {"value": value, "defenders": x, "attackers": y,
                       "support": {"defenders": in_d, "attackers": in_a},
                       "largest": {"defenders": largest[0], "attackers": largest[1]}}
    scores_d, scores_a = payoff.mean(axis=1), payoff.mean(axis=0)
    out["scores"] = {"defenders": scores_d, "attackers": scores_a}
    out["top"] = {"defenders": _top(scores_d, top), "attackers": _top(-scores_a, top)}
    if "alpharank" in targets:
        mass_d, mass_a = alpha_rank(payoff)
        out["alpharank"] = {"defenders": _top(-mass_d, top), "attackers": _top(-mass_a, top),
                            "mass": {"defenders": mass_d, "attackers": mass_a}}
    return out


def _top(score: np.ndarray, top: int) -> list[int]:
    """Indices of the strategies fewer than ``top`` of which score lower, best first (a tie
    at the ``top``-th place is in whole: the top may hold more than ``top``)."""
    order = np.argsort(score, kind="stable")
    return order[_tied_ranks(score[None, order])[0] < top].tolist()


def _tied_ranks(scores: np.ndarray) -> np.ndarray:
    """Per row of ``scores`` (draws x strategies), each strategy's rank with ties shared:
    how many strategies score lower (0 best)."""
    ordered = np.sort(scores, axis=1)
    return np.stack([np.searchsorted(o, row, side="left") for o, row in zip(ordered, scores,
                                                                             strict=True)])


def _ranks(scores: np.ndarray) -> np.ndarray:
    """Per row of ``scores`` (draws x strategies), each strategy's rank (0 best: lowest)."""
    order = np.argsort(scores, axis=1, kind="stable")
    ranks = np.empty_like(order)
    np.put_along_axis(ranks, order, np.arange(scores.shape[1])[None, :], axis=1)
    return ranks


@dataclass
class Assessment:
    """What the draws say of each strategy (arrays over a team's strategies)."""

    point: dict[str, Any]
    teams: dict[str, dict[str, Any]] = field(default_factory=dict)
    value: dict[str, float] | None = None
    joint: dict[str, float] = field(default_factory=dict)
    """Per target: the share of draws whose whole answer (every strategy's place) is the
    point estimate's."""
    confidence: float = 1.0

    @property
    def settled(self) -> bool:
        """Whether every strategy's place is settled, for every target, and the answer as a
        whole holds in at least ``confidence`` of the draws."""
        return (all(not team["open"].any() for team in self.teams.values())
                and all(share >= self.confidence for share in self.joint.values()))


def _interval(samples: np.ndarray, confidence: float) -> tuple[np.ndarray, np.ndarray]:
    tail = (1 - confidence) / 2
    low, high = np.quantile(samples, [tail, 1 - tail], axis=0)
    return low, high


def draws_rng(seed: int, used: int) -> np.random.Generator:
    """The generator of an assessment's draws, made from the league's own seed
    (``LeagueOptions.seed``, not the tournament's) and how many matches are measured: the
    same stored matches give the same report, whether this run measured them or an earlier
    one did."""
    return np.random.default_rng([seed, used])


def assess(stats: Stats, options: LeagueOptions, rng: np.random.Generator,
           twins: Twins | None = None) -> Assessment:
    """Judge every strategy's place on ``options.draws`` payoff matrices drawn from what is
    measured (with ``twins``, drawn for their classes: strategies that play alike are one,
    and tie)."""

    if twins is None:
        twins = Twins.none(*stats.n.shape)
    pooled = stats.pooled(twins)
    cls_d, cls_a = twins.defenders, twins.attackers
    mean = pooled.estimate()[0][np.ix_(cls_d, cls_a)]
    point = ranking(mean, options.top, options.targets, options.resolution)
    draws = pooled.draw(rng, options.draws)[:, cls_d][:, :, cls_a]
    result = Assessment(point, confidence=options.confidence)
    agree = {t: np.ones(options.draws, dtype=bool) for t in options.targets}
    scores = {"defenders": draws.mean(axis=2), "attackers": -draws.mean(axis=1)}
    teams = {team: _score_figures(score, point, team, options, agree)
             for team, score in scores.items()}
    if "nash" in options.targets:
        result.value = _nash_figures(draws, point, options, teams, agree)
    if "alpharank" in options.targets:
        agree["alpharank"] = _alpharank_figures(draws, point, options, teams,
                                                agree["alpharank"])
    result.teams = teams
    block = (_support_block(pooled, result, options, twins) if "nash" in options.targets
             else None)
    for team, figures in teams.items():
        _settle(figures, options, _unguarded(pooled, point, twins, team, options, block)
                if GUARD_SAMPLES else {})
    result.joint = {t: float(v.mean()) for t, v in agree.items()}
    return result


def _score_figures(score: np.ndarray, point: dict[str, Any], team: str,
                   options: LeagueOptions, agree: dict[str, np.ndarray]) -> dict[str, Any]:
    """A team's leaderboard figures over the draws (``score``: draws x strategies, lower
    better): rank and score intervals, its top-K and rank shares; narrows ``agree``'s
    ``top`` and ``order`` to the draws that agree with the point estimate."""
    c = options.confidence
    ranks = _tied_ranks(score)
    low, high = _interval(ranks, c)
    s_low, s_high = _interval(np.abs(score), c)
    at_rank = ranks == _tied_ranks(point["scores"][team][None, :]
                                   * (1 if team == "defenders" else -1))
    # within the resolution of the K-th score: tied with it, in or out
    sure_in, sure_out = _boundary(score, options.top, options.resolution)
    band = ~sure_in & ~sure_out
    if "top" in agree:
        member = _members(point["top"][team], score.shape[1])
        agree["top"] &= ~((sure_in & ~member) | (sure_out & member)).any(axis=1)
    if "order" in agree:
        agree["order"] &= at_rank.all(axis=1)
    return dict(rank_low=low, rank_high=high, score_low=s_low, score_high=s_high,
                p_top=(ranks < options.top).mean(axis=0), p_rank=at_rank.mean(axis=0),
                p_tied=band.mean(axis=0), p_top_in=(sure_in | band).mean(axis=0),
                p_top_out=(sure_out | band).mean(axis=0))


def _nash_figures(draws: np.ndarray, point: dict[str, Any], options: LeagueOptions,
                  teams: dict[str, dict[str, Any]], agree: dict[str, np.ndarray]
                  ) -> dict[str, float]:
    """Each strategy's Nash weight over the draws (each draw's own equilibrium) and its
    support membership (each draw's best responses to its own equilibrium; with
    ``OWN_EQUILIBRIA`` off, ``_near_best``: to the point estimate's), into
    ``teams``; narrows ``agree["nash"]``. Returns the value's mean and interval."""
    solved = [nash(m) for m in draws]
    lo, hi = _interval(np.array([s[0] for s in solved]), options.confidence)
    for i, team in enumerate(("defenders", "attackers")):
        weights = np.array([s[1 + i] for s in solved])
        low, high = _interval(weights, options.confidence)
        near = np.abs(weights - point["nash"][team]) <= options.weight_tolerance
        support = (np.array([best_responses(m, options.resolution, v[0])[i]
                             for m, v in zip(draws, solved, strict=True)]) if OWN_EQUILIBRIA
                   else _near_best(draws, point, team, options.resolution))
        teams[team].update(weight_low=low, weight_high=high, weight_mean=weights.mean(axis=0),
                           p_support=support.mean(axis=0), p_weight=near.mean(axis=0))
        agree["nash"] &= (support == point["nash"]["support"][team]).all(axis=1)
        if options.weight_tolerance:
            agree["nash"] &= near.all(axis=1)
    return {"mean": float(point["nash"]["value"]), "low": float(lo), "high": float(hi)}


def _alpharank_figures(draws: np.ndarray, point: dict[str, Any], options: LeagueOptions,
                       teams: dict[str, dict[str, Any]], agree: np.ndarray) -> np.ndarray:
    """Each strategy's alpha-rank mass and top-K share over the first ``ALPHARANK_DRAWS``
    draws, into ``teams``; returns ``agree`` over those draws, narrowed to those that agree
    with the point estimate."""
    masses = [alpha_rank(m) for m in draws[:ALPHARANK_DRAWS]]
    agree = agree[:len(masses)].copy()
    for i, team in enumerate(("defenders", "attackers")):
        mass = np.array([m[i] for m in masses])
        in_top = _ranks(-mass) < options.top
        teams[team].update(mass_mean=mass.mean(axis=0), p_alpha_top=in_top.mean(axis=0))
        agree &= (in_top == _members(point["alpharank"][team], mass.shape[1])).all(axis=1)
    return agree


def _settle(figures: dict[str, Any], options: LeagueOptions, thin: dict[str, np.ndarray]
            ) -> None:
    """Per target, whether each strategy's place is settled (in, or out, in at least
    ``confidence`` of the draws; for ``top``, in or tied, or out or tied; for ``order``,
    holding its rank; not while it rests on heavy pairings measured too ``thin``), and how
    open it is (``open``: 0 when settled for every target)."""
    c = options.confidence
    keys = {"nash": "p_support", "top": "p_top", "alpharank": "p_alpha_top"}
    spread = [4 * figures[keys[t]] * (1 - figures[keys[t]]) for t in options.targets
              if t in keys]
    settled = {t: (figures[keys[t]] >= c) | (figures[keys[t]] <= 1 - c)
               for t in options.targets if t in keys}
    if "top" in options.targets:
        settled["top"] = (figures["p_top_in"] >= c) | (figures["p_top_out"] >= c)
    if "order" in options.targets:
        spread.append(1 - figures["p_rank"])
        settled["order"] = figures["p_rank"] >= c
    if "nash" in options.targets and options.weight_tolerance:
        spread.append(1 - figures["p_weight"])
        settled["nash"] = settled["nash"] & (figures["p_weight"] >= c)
    for target, lacking in thin.items():
        settled[target] = settled[target] & ~lacking
    figures["settled"] = settled
    figures["open"] = np.where(np.all(list(settled.values()), axis=0), 0.0,
                               np.maximum(np.max(spread, axis=0), 1e-3))


SETTLED_WEIGHT = 0.02
"""The least weight a settled place keeps in the schedule (an open one's is 1): a settled
place that still disagrees with the point estimate in some draws keeps more, in proportion."""
BLOCK_MARGIN = 0.02
"""Infiltrations per match, beyond the resolution, within which of the value a strategy
counts as a possible member of the Nash support (``_support_block``)."""
BLOCK_P = 0.5
"""Share of draws in which a strategy in the Nash support counts as a possible member."""
BLOCK_SHARE = 0.5
"""Most of a batch the support block takes."""
BLOCK_WHOLE = True
"""Whether a Nash place waits for the support block measured on every sample (the
equilibrium's mixture is then the round robin's wherever the block holds the support)."""
OWN_EQUILIBRIA = True
"""Whether each draw's Nash support is judged against that draw's own equilibrium (as the
round robin's is against its own), not the point estimate's alone."""
GUARD_SAMPLES = 4
"""Samples a heavy pairing (``_thin``, ``_top_cells``) is measured on before a place resting
on it can settle."""
GUARD_WEIGHT = 0.1
"""Equilibrium weight (Nash) or share of the opponents (top) that makes a pairing heavy."""
TOP_GUARD_MARGIN = 0.15
"""Infiltrations per match from the top-K boundary within which a strategy's top place
rests on its pairings with the large classes of opponents (see ``_top_cells``)."""


def _guarded(stats: Stats, cells: np.ndarray) -> np.ndarray:
    """Of the class pairings ``cells``, the samples each still needs to reach
    ``GUARD_SAMPLES`` (half the samples, where a pairing has fewer than twice that)."""
    least = min(GUARD_SAMPLES, (stats.samples + 1) // 2)
    return np.where(cells, np.maximum(least - stats.n, 0), 0)


def _class_mixtures(point: dict[str, Any], twins: Twins) -> tuple[np.ndarray, np.ndarray]:
    """The point estimate's largest-support equilibrium, summed over each class."""
    return (_by_class(point["nash"]["largest"]["defenders"], twins.defenders, "sum"),
            _by_class(point["nash"]["largest"]["attackers"], twins.attackers, "sum"))


def _thin(stats: Stats, point: dict[str, Any], twins: Twins) -> np.ndarray:
    """Per class pairing, the samples still to measure before a Nash place resting on it can
    settle. A strategy's deviation gain rests on its pairings with the other team's
    strategies of at least ``GUARD_WEIGHT`` in the point estimate's equilibrium; an
    interaction there (a weak attacker that beats one strong defender) is what the model of
    unmeasured matches predicts worst, so those pairings are measured on ``GUARD_SAMPLES``
    samples first."""
    x, y = _class_mixtures(point, twins)
    return _guarded(stats, (x[:, None] >= GUARD_WEIGHT) | (y[None, :] >= GUARD_WEIGHT))


def _top_cells(stats: Stats, point: dict[str, Any], twins: Twins, team: str, top: int
               ) -> np.ndarray:
    """Per class pairing, the samples still to measure before the top place of a strategy
    of ``team`` within ``TOP_GUARD_MARGIN`` of the boundary can settle: its pairings with the
    opponents' classes holding at least ``GUARD_WEIGHT`` of the opponents (where an
    interaction the model cannot predict moves its score most)."""
    own, other = ((twins.defenders, twins.attackers) if team == "defenders"
                  else (twins.attackers, twins.defenders))
    scores = point["scores"][team] * (1 if team == "defenders" else -1)
    if top >= len(scores):
        return np.zeros(stats.n.shape, dtype=np.int64)
    ordered = np.sort(scores)
    boundary = (ordered[top - 1] + ordered[top]) / 2
    near = _by_class((np.abs(scores - boundary) < TOP_GUARD_MARGIN).astype(float), own,
                     "max") > 0
    heavy = np.bincount(other) / len(other) >= GUARD_WEIGHT
    return _guarded(stats, np.outer(near, heavy) if team == "defenders"
                    else np.outer(heavy, near))


def _unguarded(stats: Stats, point: dict[str, Any], twins: Twins, team: str,
               options: LeagueOptions, block: np.ndarray | None = None
               ) -> dict[str, np.ndarray]:
    """Per target, per strategy of ``team``: whether its place rests on heavy pairings not
    measured on ``GUARD_SAMPLES`` samples yet, or (``nash``, with ``block``: the support
    block's class pairings, ``_support_block``) on pairings of the support block not
    measured on every sample (it may not settle)."""
    out = {}
    rows = team == "defenders"
    classes = twins.defenders if rows else twins.attackers
    cells = {}
    if "nash" in options.targets:
        cells["nash"] = _thin(stats, point, twins)
        if block is not None and BLOCK_WHOLE:
            cells["nash"] = np.maximum(cells["nash"], np.where(block, stats.samples - stats.n,
                                                               0))
    if "top" in options.targets:
        cells["top"] = _top_cells(stats, point, twins, team, options.top)
    for target, left in cells.items():
        lacking = np.asarray((left > 0).any(axis=1 if rows else 0))
        out[target] = lacking[classes]
    return out


def _support_block(stats: Stats, assessment: Assessment, options: LeagueOptions,
                   twins: Twins) -> np.ndarray:
    """Class pairings between the strategies that may be in the Nash support: each within
    the resolution plus ``BLOCK_MARGIN`` of the value against the point estimate's
    equilibrium, or in the support in more than ``BLOCK_P`` of the draws. The equilibrium's
    mixtures, and so every strategy's deviation gain, rest on these pairings."""
    point, teams = assessment.point, assessment.teams
    mean = stats.estimate()[0]
    x, y = _class_mixtures(point, twins)
    value = x @ mean @ y
    near = options.resolution + BLOCK_MARGIN
    in_d = (mean @ y <= value + near) | (
        _by_class(teams["defenders"]["p_support"], twins.defenders, "max") > BLOCK_P)
    in_a = (x @ mean >= value - near) | (
        _by_class(teams["attackers"]["p_support"], twins.attackers, "max") > BLOCK_P)
    return np.outer(in_d, in_a)


def _near_best(draws: np.ndarray, point: dict[str, Any], team: str, resolution: float
               ) -> np.ndarray:
    """Per draw and strategy of ``team``: whether, in that draw's payoffs, the strategy does
    within ``resolution`` as well against the point estimate's largest-support equilibrium
    of the other team as that equilibrium's own mixture does (a drawn game's own equilibrium
    is not used: its noise would make a strategy tight in the point estimate look out)."""
    x, y = point["nash"]["largest"]["defenders"], point["nash"]["largest"]["attackers"]
    value = np.einsum("d,nda,a->n", x, draws, y)[:, None]
    if team == "defenders":
        return np.einsum("nda,a->nd", draws, y) <= value + resolution + 2e-8
    return np.einsum("d,nda->na", x, draws) >= value - resolution - 2e-8


def _boundary(score: np.ndarray, top: int, resolution: float) -> tuple[np.ndarray, ...]:
    """Per row of ``score`` (draws x strategies, lower better): the strategies surely in
    the top ``top`` (better than the first one out by more than ``resolution``) and those
    surely out (worse than the last one in by more); the others are tied at its boundary."""
    ordered = np.sort(score, axis=1)
    if top >= score.shape[1]:
        return np.ones(score.shape, dtype=bool), np.zeros(score.shape, dtype=bool)
    last_in, first_out = ordered[:, top - 1:top], ordered[:, top:top + 1]
    return (score < first_out - resolution - 1e-12, score > last_in + resolution + 1e-12)


def _members(indices: list[int], size: int) -> np.ndarray:
    out = np.zeros(size, dtype=bool)
    out[indices] = True
    return out


def _by_class(values: np.ndarray, classes: np.ndarray, how: str) -> np.ndarray:
    """Per class, the largest (``max``) or the sum (``sum``) of its members' ``values``."""
    out = np.zeros(int(classes.max()) + 1)
    (np.maximum if how == "max" else np.add).at(out, classes, values)
    return out


def _statistic_weights(assessment: Assessment, options: LeagueOptions, twins: Twins,
                       var: np.ndarray) -> np.ndarray:
    """Per class pairing (``var``: the variance of each pairing's mean): how much a cut of
    that variance narrows the open places, each place judged by a linear statistic of the
    pairing means (``nash``: the strategy's deviation gain at the point estimate's
    equilibrium, its pairings with the other team weighted by the mixture and the value's
    by both; ``top``: its score, over the opponents by class size). Each statistic counts by
    its squared coefficient over its own variance (the share of its uncertainty a match
    there removes), times how open its place is."""
    cls_d, cls_a = twins.defenders, twins.attackers
    teams, point = assessment.teams, assessment.point
    weight = np.zeros(var.shape)

    def openness(team: str, target: str, classes: np.ndarray) -> np.ndarray:
        # a settled place that still disagrees with the point estimate in some draws keeps
        # weight in proportion (the whole answer must hold in ``confidence`` of them)
        figures = teams[team]
        if target == "nash":
            agree = np.where(point["nash"]["support"][team], figures["p_support"],
                             1 - figures["p_support"])
        else:
            agree = np.where(_members(point["top"][team], len(classes)), figures["p_top_in"],
                             figures["p_top_out"])
        doubt = np.clip((1 - agree) / (1 - options.confidence), SETTLED_WEIGHT, 1.0)
        return _by_class(np.where(figures["settled"][target], doubt, 1.0), classes, "max")

    if "nash" in options.targets:
        x, y = _class_mixtures(point, twins)
        x2, y2 = x ** 2, y ** 2
        # defender d's gain: sum_a y_a (P[d, a] - sum_d' x_d' P[d', a]); an attacker's alike
        shared = x2 @ var @ y2
        var_d = np.maximum((1 - 2 * x) * (var @ y2) + shared, 1e-12)
        w_d = openness("defenders", "nash", cls_d) / var_d
        weight += y2[None, :] * (w_d * (1 - 2 * x) + x2 * w_d.sum())[:, None]
        var_a = np.maximum((1 - 2 * y) * (x2 @ var) + shared, 1e-12)
        w_a = openness("attackers", "nash", cls_a) / var_a
        weight += x2[:, None] * (w_a * (1 - 2 * y) + y2 * w_a.sum())[None, :]
    if "top" in options.targets:
        share_d, share_a = np.bincount(cls_d) / len(cls_d), np.bincount(cls_a) / len(cls_a)
        open_d = openness("defenders", "top", cls_d) / np.maximum(var @ share_a ** 2, 1e-12)
        open_a = openness("attackers", "top", cls_a) / np.maximum(share_d ** 2 @ var, 1e-12)
        weight += open_d[:, None] * share_a[None, :] ** 2 + open_a[None, :] * share_d[:, None] ** 2
    return weight


def _legacy_weights(assessment: Assessment, options: LeagueOptions, twins: Twins
                    ) -> np.ndarray | None:
    """``order`` and ``alpharank``: each pairing weighed by how open its strategies' places
    are (a settled one keeps ``RECHECK``), by alpha-rank mass for ``alpharank``; None when
    neither is a target."""
    if "order" not in options.targets and "alpharank" not in options.targets:
        return None
    cls_d, cls_a = twins.defenders, twins.attackers
    teams = assessment.teams
    open_d, open_a = (np.maximum(_by_class(teams[t]["open"], c, "max"), RECHECK)
                      for t, c in (("defenders", cls_d), ("attackers", cls_a)))
    size_d, size_a = np.bincount(cls_d), np.bincount(cls_a)
    weight = np.zeros((len(size_d), len(size_a)))
    if "order" in options.targets:
        weight += (open_d[:, None] * size_a[None, :] / len(cls_a)
                   + open_a[None, :] * size_d[:, None] / len(cls_d))
    if "alpharank" in options.targets:
        md, ma = (_by_class(teams[t]["mass_mean"], c, "sum")
                  for t, c in (("defenders", cls_d), ("attackers", cls_a)))
        weight += ma[None, :] * open_d[:, None] + md[:, None] * open_a[None, :]
    return weight


def _forced(stats: Stats, assessment: Assessment, options: LeagueOptions, twins: Twins,
            size: int) -> np.ndarray:
    """Matches per class pairing played before any other of a batch of ``size``: the
    support block in full (``_support_block``, up to ``BLOCK_SHARE`` of the batch), then
    the heavy pairings' first ``GUARD_SAMPLES`` samples (``_thin``, ``_top_cells``); where
    they do not fit, the pairings of the equilibrium's heaviest strategies first."""
    point = assessment.point
    out = np.zeros(stats.n.shape, dtype=np.int64)
    if "nash" not in options.targets and "top" not in options.targets:
        return out
    if "nash" in options.targets:
        x, y = _class_mixtures(point, twins)
        rank = np.outer(x + 1e-3, y + 1e-3)
    else:
        rank = np.ones(stats.n.shape)
    wanted = []
    if "nash" in options.targets:
        block = _support_block(stats, assessment, options, twins)
        wanted.append((np.where(block, stats.samples - stats.n, 0), int(BLOCK_SHARE * size)))
    guard = np.zeros(stats.n.shape, dtype=np.int64)
    if "nash" in options.targets:
        guard = _thin(stats, point, twins)
    if "top" in options.targets:
        for team in ("defenders", "attackers"):
            guard = np.maximum(guard, _top_cells(stats, point, twins, team, options.top))
    wanted.append((guard, size))
    for cells, room in wanted:
        cells = np.where(out > 0, 0, cells)
        room = min(room, size - int(out.sum()))
        if cells.sum() > room:
            order = np.argsort(-((cells > 0) * rank).ravel(), kind="stable")
            keep = np.zeros(cells.size, dtype=bool)
            keep[order[np.cumsum(cells.ravel()[order]) <= room]] = True
            cells = np.where(keep.reshape(cells.shape), cells, 0)
        out += cells
    return out


def schedule(stats: Stats, assessment: Assessment, options: LeagueOptions,
             size: int, twins: Twins | None = None) -> list[tuple[int, int, int]]:
    """The next ``size`` matches (defender, attacker, sample): first those ``_forced``
    plays (the support block; the heavy pairings a place may not settle without), then the
    pairings whose next matches most narrow the statistics of the open places
    (``_statistic_weights``: each pairing's variance cut by one more match, up to
    ``LOOKAHEAD`` more). With ``twins``, ``stats`` are their classes' (``pooled``), the
    assessment their strategies', and the matches are of the classes' first members."""
    if twins is None:
        twins = Twins.none(*stats.n.shape)
    n_d, n_a = stats.n.shape
    extra = np.arange(0, min(LOOKAHEAD, stats.samples) + 1)
    se = np.nan_to_num(stats.se_after(extra), posinf=0.0)
    var = se ** 2
    room = stats.n[..., None] + extra[None, None, 1:] <= stats.samples
    priority = (_statistic_weights(assessment, options, twins, var[..., 0])[..., None]
                * (var[..., :-1] - var[..., 1:]))
    legacy = _legacy_weights(assessment, options, twins)
    if legacy is not None:
        priority += legacy[..., None] * (se[..., :-1] - se[..., 1:])
    forced = _forced(stats, assessment, options, twins, size)
    free = np.repeat((forced == 0).ravel(), room.shape[-1]) & room.ravel()
    flat = np.where(free, priority.ravel(), -np.inf)
    take = min(size - int(forced.sum()), int((flat > 0).sum()))
    if take <= 0 and not forced.any():  # nothing measurable helps: the least measured
        take = min(size, int(room[..., 0].sum()))
        flat = np.where(room.ravel(), -np.repeat(stats.n.ravel(), room.shape[-1]), -np.inf)
    chosen = np.argpartition(-flat, take - 1)[:take] if take > 0 else np.zeros(0, dtype=int)
    counts = np.bincount(chosen // room.shape[-1], minlength=n_d * n_a).reshape(n_d, n_a)
    counts += forced
    first_d, first_a = _first_members(twins.defenders), _first_members(twins.attackers)
    picks: list[tuple[int, int, int]] = []
    for d, a in zip(*np.nonzero(counts), strict=True):
        picks.extend((int(first_d[d]), int(first_a[a]), s)
                     for s in stats.next_samples(d, a, int(counts[d, a])))
    return picks


def first_picks(stats: Stats, twins: Twins, probes: tuple[np.ndarray, np.ndarray],
                size: int) -> list[tuple[int, int, int]]:
    """The matches played before any assessment, in stages (a stage waits for the one
    before): every strategy against the probe opponents on sample 0 (``probes``: defenders,
    attackers); the strategies that played alike so far against the first half of the
    probes on the next samples, until ``TWIN_MATCHES`` matches on ``TWIN_SAMPLES`` samples
    confirm them; then every class pairing once, by the classes' first members."""
    n_d, n_a = stats.n.shape
    probe_d, probe_a = probes
    cells = [(d, a, 0) for d in range(n_d) for a in probe_a]
    cells += [(d, a, 0) for d in probe_d for a in range(n_a) if a not in probe_a]
    picks = [c for c in cells if not stats.played[c]]
    if picks:
        return picks[:size]
    verify = TWIN_SAMPLES - 1
    for team, probe in (("defenders", probe_a), ("attackers", probe_d)):
        settled = twins.confirmed(team)
        for members in twins.members(team):
            if len(members) < 2 or settled[members].all():
                continue
            for s in range(1, min(verify, stats.samples - 1) + 1):
                for opponent in probe[:max(1, len(probe) // 2)]:
                    picks += [(int(m), int(opponent), s) if team == "defenders" else
                              (int(opponent), int(m), s) for m in members]
    picks = list(dict.fromkeys(c for c in picks if not stats.played[c]))
    if picks:
        return picks[:size]
    picks = twin_checks(stats, twins, TWIN_CHECK)
    if picks:
        return picks[:size]
    pooled = stats.pooled(twins)
    first_d, first_a = _first_members(twins.defenders), _first_members(twins.attackers)
    for cd, ca in zip(*np.nonzero(pooled.n == 0), strict=True):
        picks.append((int(first_d[cd]), int(first_a[ca]), pooled.next_samples(cd, ca, 1)[0]))
        if len(picks) >= size:
            break
    return picks


def twin_checks(stats: Stats, twins: Twins, samples: int,
                classes: dict[str, np.ndarray] | None = None) -> list[tuple[int, int, int]]:
    """The matches that check strategies taken as one against every opponent class: each
    member of a class of several (of ``classes``, per team a mask over classes; all when
    None) and its class's first member, against each opponent class's first member, on
    ``samples`` samples, the k-th opponent class on samples k * ``samples`` onwards
    (wrapping: a difference that shows on some seeds only is met on every seed), those not
    measured yet. A member
    that plays one of them otherwise is split from its class (``find_twins``): the pooled
    row then rests only on matches checked where it matters, not on the probes alone."""
    first = {"defenders": _first_members(twins.defenders),
             "attackers": _first_members(twins.attackers)}
    picks: list[tuple[int, int, int]] = []
    for team, other in (("defenders", "attackers"), ("attackers", "defenders")):
        for k, members in enumerate(twins.members(team)):
            if len(members) < 2 or (classes is not None and not classes[team][k]):
                continue
            for m in members:
                for k, o in enumerate(first[other]):
                    spread = [(k * samples + r) % stats.samples for r in range(samples)]
                    picks += [(int(m), int(o), s) if team == "defenders" else
                              (int(o), int(m), s) for s in spread]
    return list(dict.fromkeys(c for c in picks if not stats.played[c]))


def heavy_classes(stats: Stats, assessment: Assessment, options: LeagueOptions,
                  twins: Twins) -> dict[str, np.ndarray]:
    """Per team, a mask over classes: those the answer rests on (a possible member of the
    Nash support, ``_support_block``; a strategy within ``TOP_GUARD_MARGIN`` of its team's
    top-K boundary). Their members are checked on ``TWIN_HEAVY`` samples against every
    opponent class (``twin_checks``) before the league stops."""
    n_d, n_a = stats.n.shape
    out = {"defenders": np.zeros(n_d, dtype=bool), "attackers": np.zeros(n_a, dtype=bool)}
    if "nash" in options.targets:
        block = _support_block(stats, assessment, options, twins)
        out["defenders"] |= block.any(axis=1)
        out["attackers"] |= block.any(axis=0)
    if "top" in options.targets:
        point = assessment.point
        for team, classes in (("defenders", twins.defenders), ("attackers", twins.attackers)):
            scores = point["scores"][team] * (1 if team == "defenders" else -1)
            if options.top < len(scores):
                ordered = np.sort(scores)
                boundary = (ordered[options.top - 1] + ordered[options.top]) / 2
                near = (np.abs(scores - boundary) < TOP_GUARD_MARGIN).astype(float)
                out[team] |= _by_class(near, classes, "max") > 0
    return out


# -- the league's run ------------------------------------------------------------------------


@dataclass
class LeagueResult:
    """What a league did and what it found."""

    run: Run
    stats: Stats
    assessment: Assessment
    played: int
    reused: int
    errors: int
    """Matches the tool failed to play (played again when the league is resumed)."""
    faults: int
    """Matches a strategy's fault ended."""
    stopped: str
    """``settled``, ``budget`` or ``complete`` (every match of the round robin measured)."""
    wall_s: float
    batches: int
    changed: list[tuple[str, str]] = field(default_factory=list)
    """Pairings (defender, attacker) whose stored matches other code or settings played
    than would play them now (``runner.changed_pairings``): kept as stored."""


class League:
    """A league over a configuration's defenders, attackers, arenas and seeds, stored in
    the run ``config.run_name`` (made ``league-DIGEST`` when it has no name)."""

    def __init__(self, store: Store, config: TournamentConfig, options: LeagueOptions, *,
                 executor: str = "pool", jobs: int = 1, dask: str | None = None,
                 on_batch: Callable[[League], None] | None = None,
                 on_match: Callable[[dict[str, Any], dict[str, Any]], None] | None = None,
                 on_start: Callable[[int, int], None] | None = None) -> None:
        options.check()
        config = dataclasses.replace(config, defenders=tuple(sorted(config.defenders)),
                                     attackers=tuple(sorted(config.attackers)))
        if not config.name:
            config = dataclasses.replace(config, name=f"league-{config.digest}")
        self.store, self.options, self.config = store, options, config
        self.executor, self.jobs, self.dask = executor, jobs, dask
        self.on_batch, self.on_match, self.on_start = on_batch, on_match, on_start
        self.counts = {"played": 0, "reused": 0, "fault": 0, "error": 0, "batches": 0}
        self.twins = Twins.none(len(config.defenders), len(config.attackers))
        self.owners: dict[str, Sequence[Any]] | None = None
        """Per team, each strategy's plugins (``code_owners``), known once it runs."""

    # the design: sample s of a pairing is cell order[s] of the (seed index, arena) grid,
    # arena order[s] % arenas at seed index order[s] // arenas
    def _key(self, d: int, a: int, sample: int) -> tuple[str, str, str, int]:
        arenas, cell = self.config.arenas, int(self.order[sample])
        return (arenas[cell % len(arenas)], self.config.defenders[d],
                self.config.attackers[a], cell // len(arenas))

    def _open(self) -> tuple[Run, Stats]:

        config = self.config
        check_config(config, sized=False)
        run, _ = open_run(self.store, config)
        self.stamp_before = stamp_before(self.store, run)
        self.store.hold_run(run.id)  # delete refuses it between batches too
        self.store.note_stop(run.id, None)  # until it stops again
        top = max(resolve_arena(a, config.rules).attackers.count for a in config.arenas)
        cells = len(config.arenas) * config.seeds
        stats = Stats(len(config.defenders), len(config.attackers), cells, top)
        order_seed = self.options.order_seed
        self.order = np.random.default_rng(
            self.store.league_secret(run.id) if order_seed is None else order_seed
        ).permutation(cells)
        sample_of = np.argsort(self.order)
        index_d = {n: i for i, n in enumerate(config.defenders)}
        index_a = {n: i for i, n in enumerate(config.attackers)}
        index_r = {n: i for i, n in enumerate(config.arenas)}
        for m in self.store.summary_rows(run.id):  # streamed: memory flat in the rows
            stats.add(index_d[m["defender"]], index_a[m["attacker"]],
                      int(sample_of[m["seed_index"] * len(config.arenas) + index_r[m["arena"]]]),
                      m["infiltrations"], m["fingerprint"])
        return run, stats

    def run(self) -> LeagueResult:
        """Play batches until the ranking is settled, the budget spent or every match
        measured."""
        try:
            return self._run()
        finally:
            if hasattr(self, "run_row"):
                restamp(self.store, self.run_row, self.config, self.stamp_before)
            self.store.release_claims()  # of matches and of the run, however it ends

    def _run(self) -> LeagueResult:
        t0 = time.perf_counter()

        self.run_row, self.stats = self._open()
        self.identities = config_identities(self.config)
        changed = self._changed()
        self.owners = self._owners()
        stats, options = self.stats, self.options
        rng = np.random.default_rng(options.seed)
        n_d, n_a = stats.n.shape
        probes = (np.sort(rng.permutation(n_d)[:PROBES]), np.sort(rng.permutation(n_a)[:PROBES]))
        full = int(stats.played.size)
        budget = min(options.budget or full, full)
        if self.on_start is not None:
            self.on_start(budget, min(stats.used, budget))
        cluster = None
        address = self.dask
        try:
            if self.dask == "local":
                cluster, address = _local_cluster(self.jobs)
            while True:
                self.twins = find_twins(stats, self.owners)
                size = min(options.batch, budget - stats.used)
                picks = first_picks(stats, self.twins, probes, size) if size > 0 else []
                self.assessment = None if picks else self._assess()
                checks = [] if self.assessment is None else twin_checks(
                    stats, self.twins, TWIN_HEAVY,
                    heavy_classes(stats.pooled(self.twins), self.assessment, options,
                                  self.twins))
                if stats.used >= full:
                    stopped = "complete"
                    break
                if self.assessment is not None and self.assessment.settled and not checks:
                    stopped = "settled"
                    break
                if stats.used >= budget:
                    stopped = "budget"
                    break
                if not picks:
                    assert self.assessment is not None  # assessed: no first picks left
                    picks = checks[:size // 2]
                    picks += schedule(stats.pooled(self.twins), self.assessment, options,
                                      size - len(picks), self.twins)
                self._measure(picks, address)
                self.counts["batches"] += 1
                if self.on_batch is not None:
                    self.on_batch(self)
        finally:
            if cluster is not None:
                cluster.close()
        if self.assessment is None:
            self.assessment = self._assess()
        if stats.used >= full:
            self.store.finish_run(self.run_row.id)
        self.store.note_stop(self.run_row.id, None if stats.used >= full else stopped)
        return LeagueResult(self.store.run(self.run_row.id), stats, self.assessment,
                            self.counts["played"], self.counts["reused"],
                            self.counts["error"], self.counts["fault"], stopped,
                            time.perf_counter() - t0,
                            self.counts["batches"], changed)

    def _changed(self) -> list[tuple[str, str]]:
        """The run's pairings stored from other code or settings than would play them now
        (``runner.changed_pairings``): none where it holds no match yet."""
        if not self.stats.used:
            return []
        return changed_pairings(self.store, self.run_row, self.config, self.identities)

    def _owners(self) -> dict[str, Sequence[Any]]:
        """Per team, the plugins whose code each strategy plays (``code_owners``)."""
        owners = self.identities.owners
        return {"defenders": [owners[("defender", d)] for d in self.config.defenders],
                "attackers": [owners[("attacker", a)] for a in self.config.attackers]}

    def _assess(self) -> Assessment:
        """The assessment of what is measured now, the twins as found."""
        return assess(self.stats, self.options, draws_rng(self.options.seed, self.stats.used),
                      self.twins)

    def estimate(self) -> np.ndarray:
        """The payoff matrix (defenders x attackers) the league's measurements predict for
        the round robin, strategies that play alike taken as one."""
        twins = find_twins(self.stats, self.owners)
        return self.stats.pooled(twins).estimate()[0][np.ix_(twins.defenders, twins.attackers)]

    def _measure(self, picks: list[tuple[int, int, int]], address: str | None) -> None:
        """Measure the chosen matches: reuse those stored under the same identity, play the
        others on the executor, each stored as it finishes."""

        store, run_id, config, stats = self.store, self.run_row.id, self.config, self.stats
        where = {self._key(*p): p for p in picks}
        tasks = [identified_task(config, key, self.identities) for key in where]
        stored = store.stored_identities(t["identity"] for t in tasks)
        copies = [(stored[t["identity"]], key) for t, key in zip(tasks, where, strict=True)
                  if t["identity"] in stored]
        if copies:
            self.counts["reused"] += store.reuse_matches(run_id, copies)
            scores = store.match_scores(source for source, _ in copies)
            for source, key in copies:
                stats.add(*where[key], *scores[source])
        if (left := [t for t in tasks if t["identity"] not in stored]):
            ours = claimed(store, run_id, left, task_key)
            writer = MatchWriter(store, run_id)

            def done(task: dict[str, Any], row: dict[str, Any]) -> None:
                writer.add({**row, "identity": task["identity"]})
                stats.add(*where[task_key(task)], row["infiltrations"],
                          row["fingerprint"] if "fingerprint" in row else play_fingerprint(row))
                self.counts["played"] += 1
                if (kind := status_kind(row["status"])) != "normal":
                    self.counts[kind] += 1
                if self.on_match is not None:
                    self.on_match(task, row)

            with writer:
                if address is not None:
                    run_dask(ours, done, address, self.jobs, tick=writer.due)
                elif self.executor == "serial":
                    run_serial(ours, done)
                else:
                    run_pool(ours, done, self.jobs,
                             default_match_timeout(config.time_limit, config.max_steps),
                             tick=writer.due)


def _local_cluster(jobs: int) -> tuple[Any, str]:
    """A Dask LocalCluster kept for the whole league (its batches connect to it)."""
    try:
        cluster = local_cluster(jobs)
    except ImportError:
        raise TournamentError(DASK_MISSING) from None
    return cluster, cluster.scheduler_address


# -- the report ------------------------------------------------------------------------------


def report(league: League, result: LeagueResult) -> dict[str, Any]:
    """The league's result as a JSON-ready dict: what it used, why it stopped, and per
    strategy its place with intervals and whether that place is settled."""
    stats, a, options = result.stats, result.assessment, league.options
    full = int(stats.played.size)
    out: dict[str, Any] = {
        "run": {**result.run.to_dict(), "league": True}, "full": full, "used": stats.used,
        "budget": min(options.budget or full, full), "fraction": stats.used / full,
        "played": result.played, "reused": result.reused, "faults": result.faults,
        "errors": result.errors,
        "stopped": result.stopped, "settled": a.settled, "joint": a.joint,
        "batches": result.batches,
        "changed_pairings": [list(p) for p in result.changed],
        "wall_s": result.wall_s, "confidence": options.confidence, "draws": options.draws,
        "targets": list(options.targets), "top": options.top, "value": a.value,
        "resolution": options.resolution,
    }
    names = {"defenders": league.config.defenders, "attackers": league.config.attackers}
    matches = {"defenders": stats.n.sum(axis=1), "attackers": stats.n.sum(axis=0)}
    for team, labels in names.items():
        point = a.point
        # ties share their rank: strategies that play alike, or measured alike in full
        rank = _tied_ranks(point["scores"][team][None, :]
                           * (1 if team == "defenders" else -1))[0]
        entries = [_entry(league.twins, a, options, team, labels, i, int(matches[team][i]),
                          int(rank[i]) + 1) for i in range(len(labels))]
        entries.sort(key=lambda e: (e["rank"], e["strategy"]))
        out[team] = entries
    return out


def _entry(twins: Twins, a: Assessment, options: LeagueOptions, team: str,
           labels: Sequence[str], i: int, matches: int, rank: int) -> dict[str, Any]:
    """One strategy's line of the report: its matches, the strategies it plays alike, its
    score, rank and place for each target, with intervals and whether each is settled."""
    t, point = a.teams[team], a.point
    classes = twins.defenders if team == "defenders" else twins.attackers
    evidence, confirmed = twins.evidence[team], twins.confirmed(team)
    alike = [labels[int(j)] for j in np.flatnonzero(classes == classes[i]) if j != i]
    entry: dict[str, Any] = {
        "strategy": labels[i], "matches": matches, "plays_alike": alike,
        "alike_evidence": {"matches": int(evidence[0][i]), "samples": int(evidence[1][i]),
                           "confirmed": bool(confirmed[i])} if alike else None,
        "score": {"mean": float(point["scores"][team][i]),
                  "low": float(t["score_low"][i]), "high": float(t["score_high"][i])},
        "rank": rank,
        "rank_interval": [int(t["rank_low"][i]) + 1, int(t["rank_high"][i]) + 1],
        "top": {"in": i in point["top"][team], "p": float(t["p_top"][i])},
        "settled": not t["open"][i],
    }
    if "top" in options.targets:
        entry["top"]["settled"] = bool(t["settled"]["top"][i])
    if "order" in options.targets:
        entry["order"] = {"p": float(t["p_rank"][i]), "settled": bool(t["settled"]["order"][i])}
    if "nash" in options.targets:
        entry["nash"] = {"weight": float(point["nash"][team][i]),
                         "low": float(t["weight_low"][i]), "high": float(t["weight_high"][i]),
                         "in": bool(point["nash"]["support"][team][i]),
                         "p": float(t["p_support"][i]), "settled": bool(t["settled"]["nash"][i])}
    if "alpharank" in options.targets:
        entry["alpharank"] = {"mass": float(point["alpharank"]["mass"][team][i]),
                              "in": i in point["alpharank"][team],
                              "p": float(t["p_alpha_top"][i]),
                              "settled": bool(t["settled"]["alpharank"][i])}
    return entry
