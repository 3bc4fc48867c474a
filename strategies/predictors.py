"""The built-in enemy predictors: the feedback matrices G of thesis section 4.5, and baselines."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Hashable
from functools import partial

import numpy as np

from tournament import Arena, Team
from tournament.planning.feedback import (
    defense_kernel,
    distance_kernels,
    route_kernel,
    uniform_kernel,
    velocity_kernel,
)
from tournament.planning.predictor import (
    Operator,
    PredictionError,
    Predictor,
    Schedule,
    Situation,
    cached_operator,
)
from tournament.plugins.manager import shared_predictor_registry


def _constant(op: Operator, situation: Situation, horizon: int) -> Schedule:
    return [[op] * len(situation.enemy) for _ in range(horizon)]


def _sub_predictor(spec: str) -> Predictor:
    return shared_predictor_registry().create(spec)


class GDefense(Predictor):
    """Defense feedback matrix over all neighbours, (4.34)-(4.35) (section 4.5.1).

    An attacker moves to a neighbouring sector with a probability that falls with the
    sector's distance to the DZ centre; constant in time, so built once per arena.
    """

    name = "g-defense"
    teams = (Team.ATTACKER,)

    def schedule(self, arena: Arena, situation: Situation, horizon: int) -> Schedule:
        """The same operator for every unit and stage."""
        op = cached_operator(arena, ("g-defense", None), lambda: defense_kernel(arena))
        return _constant(op, situation, horizon)


class GAlt(Predictor):
    """Alternative defense feedback matrix, the n_dsn most promising neighbours, (4.41) (4.5.2).

    Only the n_dsn sectors of each neighbourhood (itself included) closest to the DZ centre
    are possible next positions; the normalisation is the one that makes rows sum to 1 (see
    ``tournament.planning.feedback.distance_kernel``). The thesis's runs use n_dsn = 6.

    Parameters:
        n_dsn: how many of the neighbourhood's sectors (itself included) the attacker may take.
    """

    name = "g-alt"
    teams = (Team.ATTACKER,)

    def __init__(self, n_dsn: int = 6) -> None:
        if n_dsn < 1:
            raise ValueError(f"n_dsn must be at least 1, not {n_dsn}")
        self.n_dsn = n_dsn

    def schedule(self, arena: Arena, situation: Situation, horizon: int) -> Schedule:
        """The same operator for every unit and stage."""
        n_dsn = None if self.n_dsn >= arena.neighbourhood + 1 else self.n_dsn
        op = cached_operator(arena, ("g-defense", n_dsn), lambda: defense_kernel(arena, n_dsn))
        return _constant(op, situation, horizon)


class GRoute(Predictor):
    """Shortest-route walk (beyond the thesis): a G like (4.34), by moves to the DZ.

    A G of the same kind as (4.34), built from the distance to the DZ in moves rather than
    to its centre.

    An attacker steps sideways (to a neighbour as far from the DZ) with probability
    ``wander``, else to a neighbour closer to it
    (``tournament.planning.feedback.route_kernel``): the law by which ``scripted`` draws its
    paths, so against those this G is exact.

    Parameters:
        wander: probability of a sideways step (``scripted``'s default: 0.3).
    """

    name = "g-route"
    teams = (Team.ATTACKER,)

    def __init__(self, wander: float = 0.3) -> None:
        if not 0.0 <= wander <= 1.0:
            raise ValueError(f"wander must be in [0, 1], not {wander}")
        self.wander = float(wander)

    def schedule(self, arena: Arena, situation: Situation, horizon: int) -> Schedule:
        """The same operator for every unit and stage."""
        op = cached_operator(arena, ("g-route", self.wander),
                             lambda: route_kernel(arena, self.wander))
        return _constant(op, situation, horizon)


class GVelocity(Predictor):
    """Velocity-based feedback matrix, (4.52)-(4.57) (section 4.5.4).

    Moves are scored by their inner product with the unit's last move (0, 1/12, 1/4 for
    < 0, = 0, > 0); staying takes the rest. Each unit is assumed to keep its direction over
    the horizon. A unit that did not move, or whose previous sector is unknown (a match's
    first step), has direction (0, 0): each neighbour gets 1/12 and staying the rest.
    """

    name = "g-velocity"

    def schedule(self, arena: Arena, situation: Situation, horizon: int) -> Schedule:
        """One operator per unit, by its last direction of motion."""
        team = situation.enemy_team
        now = np.asarray(situation.enemy)
        prev = now if situation.enemy_prev is None else np.asarray(situation.enemy_prev)
        dr = np.sign(arena.rows[now] - arena.rows[prev])
        dc = np.sign(arena.cols[now] - arena.cols[prev])
        ops = [
            cached_operator(arena, ("g-velocity", (int(r), int(c)), team),
                            partial(velocity_kernel, arena, (int(r), int(c)), team))
            for r, c in zip(dr, dc, strict=True)
        ]
        return [list(ops) for _ in range(horizon)]


class GCombined(Predictor):
    """Combined feedback matrix, (4.58) (section 4.5.5): the average of two predictors' G.

    Since I + B (G_1 + G_2) / 2 is the average of the two operators, each stage's operator
    is the mean of the two predictors' operators for that unit and stage; with ``share`` the
    weighted mean ``share G_1 + (1 - share) G_2`` (beyond the thesis, which weighs both
    alike), still a stochastic matrix.

    Parameters:
        first: the first predictor's spec (default g-alt, n_dsn = 6).
        second: the second predictor's spec (default g-velocity).
        share: the first predictor's weight, from 0 to 1 (thesis: 0.5).
    """

    name = "g-combined"

    def __init__(self, first: str = "g-alt", second: str = "g-velocity",
                 share: float = 0.5) -> None:
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"share must be from 0 to 1, not {share}")
        self.first = _sub_predictor(first)
        self.second = _sub_predictor(second)
        self.share = float(share)

    @property
    def teams(self) -> tuple[Team, ...]:  # type: ignore[override]
        """The teams both predictors can predict."""
        return tuple(t for t in self.first.teams if t in self.second.teams)

    def schedule(self, arena: Arena, situation: Situation, horizon: int) -> Schedule:
        """The weighted mean of both schedules, stage by stage and unit by unit."""
        a = self.first.schedule(arena, situation, horizon)
        b = self.second.schedule(arena, situation, horizon)
        made: dict[tuple[int, int], Operator] = {}
        w = self.share

        def mean(x: Operator, y: Operator) -> Operator:
            if (id(x), id(y)) not in made:
                key = None if x.key is None or y.key is None else ("mean", w, x.key, y.key)
                build = lambda: Operator((x.kernel * w + y.kernel * (1.0 - w)).tocsr(),  # noqa: E731
                                         key)
                made[id(x), id(y)] = build() if key is None else arena.cached(key, build)
            return made[id(x), id(y)]

        return [[mean(x, y) for x, y in zip(sa, sb, strict=True)] for sa, sb in zip(a, b,
                                                                                     strict=True)]


class GAttack(Predictor):
    """Attack feedback matrix, (4.44)-(4.51) (section 4.5.3): how attackers predict defenders.

    Defenders are assumed to close in on the attackers' most probable positions (4.44): at
    stage t each defender moves by the (4.46)-(4.47) formula with beta the distance, over the
    sectors defenders may use, to the nearest most probable attacker position at stage t
    (4.48), t = 0 being the attackers' current sectors. Those positions come from a defense
    predictor applied to the attackers themselves. G_t varies in time and is built per call.

    Parameters:
        defense: the predictor the defenders are assumed to use for the attackers.
    """

    name = "g-attack"
    teams = (Team.DEFENDER,)

    def __init__(self, defense: str = "g-alt") -> None:
        self.defense = _sub_predictor(defense)
        if Team.ATTACKER not in self.defense.teams:
            raise ValueError(f"{defense!r} cannot predict attackers")

    def most_probable(self, arena: Arena, own: np.ndarray, horizon: int) -> np.ndarray:
        """(4.44): the attackers' most probable sector at stages 0..horizon-1, (horizon, units)."""
        out = np.empty((horizon, len(own)), dtype=np.int64)
        out[0] = own
        if horizon > 1 and len(own):
            future = self.defense.predict(arena, Situation(own, Team.ATTACKER), horizon - 1)
            out[1:] = future.argmax(axis=2)
        return out

    def schedule(self, arena: Arena, situation: Situation, horizon: int) -> Schedule:
        """One operator per stage, shared by every defender."""
        if situation.own is None:
            raise PredictionError("g-attack needs the attackers' own positions (own)")
        own = np.asarray(situation.own, dtype=np.int64)
        targets = self.most_probable(arena, own, horizon)
        content = arena.content_key()
        schedule = []
        for t in range(horizon):
            op = _attack_operator(arena, content, frozenset(targets[t].tolist()))
            schedule.append([op] * len(situation.enemy))
        return schedule


_ATTACK_OPERATORS: OrderedDict[tuple, Operator] = OrderedDict()
ATTACK_CACHE = 4096
"""Operators of (4.46)-(4.47) kept per process, by arena and target set (least recently used
dropped first): the attackers' most probable sectors repeat from step to step and match to
match, and a bounded cache keeps memory flat over any number of matches."""


def _attack_operator(arena: Arena, content: Hashable, targets: frozenset[int]) -> Operator:
    """The defenders' operator pulling towards ``targets`` (their distance field's kernel)."""
    key = (content, targets)
    op = _ATTACK_OPERATORS.get(key)
    if op is not None:
        _ATTACK_OPERATORS.move_to_end(key)
        return op
    if targets:
        beta = arena.distances_from(np.fromiter(targets, dtype=np.int64),
                                    defenders=True).min(axis=0)
    else:
        beta = np.full(arena.n_sectors, np.inf)
    kernel, matrix = distance_kernels(arena, beta, Team.DEFENDER)
    op = Operator(kernel, transposed=matrix)
    _ATTACK_OPERATORS[key] = op
    if len(_ATTACK_OPERATORS) > ATTACK_CACHE:
        _ATTACK_OPERATORS.popitem(last=False)
    return op


class Uniform(Predictor):
    """Every legal move, staying included, equally likely (a weak baseline, beyond the thesis)."""

    name = "uniform"

    def schedule(self, arena: Arena, situation: Situation, horizon: int) -> Schedule:
        """The same operator for every unit and stage."""
        team = situation.enemy_team
        op = cached_operator(arena, ("uniform", team), lambda: uniform_kernel(arena, team))
        return _constant(op, situation, horizon)


class KnownPath(Predictor):
    """The enemy's true scripted path (an oracle bound on what better prediction is worth).

    Needs an enemy that follows a script (``scripted``, ``drone``): in a match the engine
    hands the planner the enemy's ``script``; elsewhere there is nothing to know.
    """

    name = "known-path"
    needs_oracle = True

    def predict(self, arena: Arena, situation: Situation, horizon: int) -> np.ndarray:
        """One-hot occupancies along the enemy's scripted next sectors."""
        self.check(arena, situation, horizon)
        plan = None if situation.oracle is None else situation.oracle(horizon)
        if plan is None:
            raise PredictionError(
                "known-path needs the enemy's script: grant the strategy the oracle "
                "(oracle=true in its spec or tournament entry), against an enemy that follows "
                "a script"
            )
        plan = np.asarray(plan, dtype=np.int64)
        units = (np.arange(len(situation.enemy)) if situation.units is None
                 else np.asarray(situation.units))
        out = np.zeros((horizon, len(units), arena.n_sectors))
        sectors = plan[:horizon][:, units]
        out[np.arange(horizon)[:, None], np.arange(len(units))[None, :], sectors] = 1.0
        return out


BUILTIN_PREDICTORS = (GDefense, GAlt, GRoute, GVelocity, GCombined, GAttack, Uniform, KnownPath)
