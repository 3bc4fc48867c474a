"""Defender baselines the LP planners must beat: stay home, greedy pursuit, assignment."""

from __future__ import annotations

import time
from typing import Literal, NamedTuple

import numpy as np

from tournament import Arena, Observation, Strategy, Team
from tournament.game.moves import resolve_clashes, step_towards
from tournament.planning.predictor import Situation
from tournament.plugins.manager import shared_predictor_registry

from .attacker_models import KNOWN_LP_ATTACKS, LINE, SHORTEST, AttackerModels
from .rollout import Forecast, play_forward

_UNREACHABLE = 1e6


SEARCH_EVERY = 5
"""Steps between two searches for posts while the forecast still lets an attacker in."""
SEARCH_DEPTH = 3
"""Posts one search may add, each stopping or putting off the forecast's next infiltration."""
SEARCH_SECONDS = 3.0
"""Wall time after which a search tries no more posts, so that a step on a large arena
keeps within a tournament's time limit (at thesis size a search takes at most about 1 s,
so there it never cuts in and the matches do not depend on the machine)."""


def _progress(forecast: Forecast) -> tuple[int, int, int]:
    """Fewer infiltrations, then the first one later, then more interceptions."""
    first = forecast.infiltrated[0][0] if forecast.infiltrated else len(forecast.defenders)
    return len(forecast.infiltrated), -first, -forecast.interceptions


class Post(NamedTuple):
    """A defender sent to wait for an attacker on one sector until a step (look-ahead)."""

    defender: int
    attacker: int
    sector: int
    until: int


class Stay(Strategy):
    """Defenders stay where they start (the do-nothing baseline)."""

    name = "stay"
    teams = (Team.DEFENDER, Team.ATTACKER)

    def step(self, obs: Observation) -> np.ndarray:
        """Every unit stays."""
        return obs.own


class Greedy(Strategy):
    """Greedy pursuit: each defender steps towards the nearest active attacker (a baseline).

    Distances are in moves over the sectors defenders may use (the DZ closed). Several
    defenders may chase one attacker.
    """

    name = "greedy"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation) -> np.ndarray:
        """Chase the nearest active attacker."""
        targets = np.flatnonzero(obs.enemy_active)
        if len(targets) == 0:
            return obs.own
        dist = self.arena.distances_from(obs.own, defenders=True)[:, obs.enemy[targets]]
        goal = obs.enemy[targets[np.argmin(dist, axis=1)]]
        desired = step_towards(self.arena, obs.own, goal, defender=True)
        return resolve_clashes(obs.own, desired)


class Assignment(Strategy):
    """Assign defenders to attackers (scipy ``linear_sum_assignment``) and intercept them.

    Each active attacker is predicted to take a shortest path into the DZ (``model =
    "shortest"``), to fly straight from where it was first seen to the DZ centre at one sector
    per step, as the RoboFlag drill's drones do (section 4.2; ``model = "line"``), or
    (``model = "adaptive"``) the line where the line model foretold each of that attacker's
    last ``memory`` moves and the shortest path did not, else the shortest path. With
    ``target = "intercept"`` the cost of sending a defender after an attacker is the first step
    k of that path at which the defender can be at the path's k-th sector in time (the
    predicted intercept point, where it then heads); with ``target = "position"`` it is the
    distance to the attacker's current sector. Defenders left over chase the nearest attacker.

    Parameters:
        target: "intercept" (predicted intercept points) or "position" (current positions).
        model: how attackers are predicted: "shortest", "line" or "adaptive".
        memory: the moves "adaptive" scores each model on.
        known: "lp" to model the built-in LP attacks too (the thesis's and the recommended
            one, planned from the board as the defenders see it): once one has foretold
            every move of an attacker (at least ``memory``), the nearest free defender that
            can reach the sector it foretells next steps onto it. Opponent modelling: it
            exploits those planners' being deterministic; "none" assumes nothing of them.
        cover: the last line (0: off). For attackers at most ``cover`` moves from the DZ,
            the defenders that can reach (or stand on) their possible next sectors take the
            ones most likely by the thesis's G_alt prediction (4.41), one defender per
            sector, to maximise the chance of an interception on the next step (``scipy``
            assignment over those sectors); the others keep their course. Attackers a model
            may foretell (an LP model of ``known`` still exact for them, or with ``model``
            other than "shortest" the line, not yet contradicted) are left to that model.
        lookahead: steps to play the match forward (0: off; needs ``known = "lp"``). Once
            an LP model has foretold every move of every active attacker, the defence plays
            the match on against those models, itself included, as far as this many steps
            (a rollout, as in Bertsekas's rollout algorithms: the simulated planners are
            the known ones, so the forecast is the match that is then played). Where the
            forecast lets an attacker in, it tries posting one free defender on the first
            or the last sector of that attacker's forecast path it can reach in time
            (waiting there until the attacker is due), plays each forward, and keeps up to
            ``SEARCH_DEPTH`` posts that each stop or put off the next infiltration, if the
            forecast with them is better (fewer let in, or as many and more stopped, or as
            many of both and a sooner end). While the match follows the forecast, it
            is played on one step at a time (so it keeps this many steps), a search is made at
            most every ``SEARCH_EVERY`` steps (and tries no more posts after
            ``SEARCH_SECONDS``), and the models take their foretold moves from it: their
            planners run once a step either way.
    """

    name = "assign"
    teams = (Team.DEFENDER,)

    def __init__(self, target: Literal["intercept", "position"] = "intercept",
                 model: Literal["shortest", "line", "adaptive"] = "shortest",
                 memory: int = 3, known: Literal["none", "lp"] = "none",
                 cover: int = 0, lookahead: int = 0) -> None:
        if memory < 1:
            raise ValueError(f"memory must be at least 1 move, not {memory}")
        if cover < 0:
            raise ValueError(f"cover must be at least 0 moves, not {cover}")
        if lookahead < 0:
            raise ValueError(f"lookahead must be at least 0 steps, not {lookahead}")
        if lookahead and known == "none":
            raise ValueError("lookahead plays the known LP attacks forward: it needs known=lp")
        import scipy.optimize  # noqa: F401 -- loaded here, not in a step (start-up stays fast)

        self.target = target
        self.model = model
        self.memory = memory
        self.known = known
        self.cover = cover
        self.lookahead = lookahead
        if cover:
            self.next_predictor = shared_predictor_registry().create("g-alt")

    def start(self, arena: Arena, team: Team, rng: np.random.Generator) -> None:
        """Forget the previous match's sightings."""
        super().start(arena, team, rng)
        self.models = AttackerModels(arena, self.memory,
                                     KNOWN_LP_ATTACKS if self.known == "lp" else ())
        self.posts: list[Post] = []
        self.forecast: Forecast | None = None
        self._searched = -SEARCH_EVERY

    def predicted_path(self, sector: int) -> np.ndarray:
        """The attacker's predicted sectors from now until it enters the DZ."""
        hop = self.arena.next_towards_dz
        path = [int(sector)]
        while not self.arena.dz_mask[path[-1]] and hop[path[-1]] != path[-1]:
            path.append(int(hop[path[-1]]))
        return np.array(path)

    def path_of(self, a: int, sector: int, step: int, models: AttackerModels | None = None
                ) -> np.ndarray:
        """The predicted path of attacker ``a`` under this assignment's model."""
        models = self.models if models is None else models
        if self.model == "line" or (self.model == "adaptive" and models.fits(a, LINE)
                                   and not models.fits(a, SHORTEST)):
            return models.line_path(a, sector, step)
        return self.predicted_path(sector)

    def step(self, obs: Observation) -> np.ndarray:
        """Solve the assignment and step towards each defender's goal."""
        ahead = self.forecast
        followed = ahead is not None and ahead.follows(obs)
        if self.model != "shortest" or self.known != "none":
            self.models.update(obs, ahead.foretold[0] if ahead is not None and followed
                               and ahead.foretold else None)
        if not obs.enemy_active.any():
            return obs.own
        if self.lookahead:
            self._look_ahead(obs, followed)
        return self._decide(obs, self.models, self.posts)

    def _decide(self, obs: Observation, models: AttackerModels, posts: list[Post]
                ) -> np.ndarray:
        """This step's destinations, given the models' records and the posts taken."""
        arena = self.arena
        active = np.flatnonzero(obs.enemy_active)
        if len(active) == 0:
            return obs.own
        held = {p.defender: p for p in posts
                if obs.step <= p.until and obs.enemy_active[p.attacker]}
        guarded = {p.attacker for p in held.values()}
        free = np.array([d for d in range(len(obs.own)) if d not in held], dtype=np.int64)
        open_ = np.array([a for a in active.tolist() if a not in guarded], dtype=np.int64)
        dist = arena.distances_from(obs.own, defenders=True)
        goal = obs.enemy[active[np.argmin(np.where(np.isfinite(dist[:, obs.enemy[active]]),
                                                   dist[:, obs.enemy[active]], _UNREACHABLE),
                                          axis=1)]]
        if len(free) and len(open_):
            cost, goals = self._costs(obs, open_, dist[free], models)
            from scipy.optimize import linear_sum_assignment

            rows, cols = linear_sum_assignment(cost)
            goal[free[rows]] = goals[rows, cols]
        for d, post in held.items():
            goal[d] = post.sector
        desired = step_towards(arena, obs.own, goal, defender=True)
        if self.cover:
            self._cover_next(obs, active, dist, desired, models, held, guarded)
        if self.known != "none":
            self._take_foretold(active, dist, desired, models, held)
        return resolve_clashes(obs.own, desired)

    def _costs(self, obs: Observation, attackers: np.ndarray, dist: np.ndarray,
               models: AttackerModels) -> tuple[np.ndarray, np.ndarray]:
        """The cost of sending each defender after each attacker, and where it then heads."""
        arena = self.arena
        n_d = len(dist)
        cost = np.empty((n_d, len(attackers)))
        goals = np.empty((n_d, len(attackers)), dtype=np.int64)
        for j, a in enumerate(attackers):
            if self.target == "position":
                cost[:, j] = dist[:, obs.enemy[a]]
                goals[:, j] = obs.enemy[a]
                continue
            path = self.path_of(a, obs.enemy[a], obs.step, models)
            path = path[~arena.dz_mask[path]] if arena.dz_mask[path].any() else path
            if len(path) == 0:
                path = np.array([obs.enemy[a]])
            reach = dist[:, path]
            in_time = reach <= np.arange(len(path))[None, :]
            first = np.where(in_time.any(axis=1), np.argmax(in_time, axis=1), len(path) - 1)
            cost[:, j] = np.where(in_time.any(axis=1), first, _UNREACHABLE / 2 + reach[:, -1])
            goals[:, j] = path[first]
        return np.where(np.isfinite(cost), cost, _UNREACHABLE), goals

    def _look_ahead(self, obs: Observation, followed: bool) -> None:
        """Play the match forward against the exact models (on from the forecast if the
        match ``followed`` it); post a defender where that stops an infiltration the
        forecast shows."""
        models = self.models
        active = np.flatnonzero(obs.enemy_active)
        if any(models.foretold(int(a)) is None for a in active):
            self.forecast = None
            return
        base = self.forecast
        if followed and base is not None:
            base = base.advanced()
            if not base.extend(self.lookahead - len(base.defenders)):
                base = None
        else:
            base = None
        searched = base is not None and obs.step < self._searched + SEARCH_EVERY
        if base is None:
            base = self._play_forward(obs, list(self.posts))
        self.forecast = base
        if base is None or not base.infiltrated or searched:
            return
        self._searched = obs.step
        self.posts = [p for p in self.posts if obs.step <= p.until]
        best, added = base, list[Post]()
        stop = time.perf_counter() + SEARCH_SECONDS
        for _ in range(SEARCH_DEPTH):
            trials = []
            for post in self._posts_against(obs, best, added):
                if time.perf_counter() > stop:
                    break
                trial = self._play_forward(obs, [*self.posts, *added, post],
                                           len(best.infiltrated))
                if trial is not None:
                    trials.append((trial, [*added, post]))
            if not trials:
                break
            trial, posts = min(trials, key=lambda t: _progress(t[0]))
            if _progress(trial) >= _progress(best):
                break
            best, added = trial, posts
            if not best.infiltrated:
                break
        if best.score() < base.score():
            self.posts.extend(added)
            self.forecast = best

    def _play_forward(self, obs: Observation, posts: list[Post], give_up: int | None = None
                      ) -> Forecast | None:
        """This policy with ``posts`` played forward against the exact models (None once
        more than ``give_up`` got in)."""
        return play_forward(self.arena, obs, self.models.fork(),
                            lambda view, models: self._decide(view, models, posts),
                            self.lookahead, self.arena.max_steps, give_up)

    def _posts_against(self, obs: Observation, forecast: Forecast, added: list[Post]
                       ) -> list[Post]:
        """Posts that may stop the forecast's first infiltration: each free defender on the
        first and on the last sector of that attacker's forecast path it can reach in time."""
        step, a = forecast.infiltrated[0]
        path = np.array([int(p[a]) for p in forecast.attackers[:step]], dtype=np.int64)
        if len(path) == 0:
            return []
        busy = {p.defender for p in [*self.posts, *added] if obs.step <= p.until}
        reach = self.arena.distances_from(obs.own, defenders=True)[:, path]
        in_time = reach <= np.arange(1, len(path) + 1)[None, :]
        out = []
        for d in range(len(obs.own)):
            if d in busy or not in_time[d].any():
                continue
            ks = np.flatnonzero(in_time[d])
            for k in sorted({int(ks[0]), int(ks[-1])}):
                out.append(Post(d, a, int(path[k]), obs.step + k + 2))
        return out

    def _cover_next(self, obs: Observation, active: np.ndarray, dist: np.ndarray,
                    desired: np.ndarray, models: AttackerModels, held: dict[int, Post],
                    guarded: set[int]) -> None:
        """Put defenders on the likeliest next sectors of the attackers near the DZ (neither
        the posted defenders nor for the attackers they wait for)."""
        arena = self.arena
        listed = [a for a in active.tolist() if arena.dist_to_dz[obs.enemy[a]] <= self.cover
                  and a not in guarded and not self._modelled(a, models)]
        if not listed:
            return
        near = np.array(listed)
        situation = Situation(obs.enemy[near], Team.ATTACKER, enemy_prev=obs.enemy_prev[near],
                              own=obs.own)
        chance = self.next_predictor.predict_total(arena, situation, 1)[0]
        chance[arena.dz_mask] = 0.0  # closed to defenders: no interception there
        sectors = np.flatnonzero(chance > 0)
        gain = np.where(dist[:, sectors] <= 1, chance[sectors], 0.0)
        gain[list(held)] = 0.0
        from scipy.optimize import linear_sum_assignment

        rows, cols = linear_sum_assignment(gain, maximize=True)
        for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
            if gain[r, c] > 0:
                desired[r] = sectors[c]

    def _modelled(self, a: int, models: AttackerModels) -> bool:
        """Whether an LP model is still exact for attacker ``a`` or the line has fitted its
        moves: then the model, not the last line, says where it goes."""
        return ((self.known != "none" and models.may_foretell(a))
                or (self.model != "shortest" and models.consistent(a, LINE)))

    def _take_foretold(self, active: np.ndarray, dist: np.ndarray, desired: np.ndarray,
                       models: AttackerModels, held: dict[int, Post]) -> None:
        """Send the nearest free defender onto each foretold next sector it can reach now
        (a posted defender only onto that of the attacker it waits for)."""
        taken = np.zeros(len(desired), dtype=bool)
        taken[list(held)] = True
        for a in active:
            nxt = models.foretold(int(a))
            if nxt is None:
                continue
            post = next((d for d, p in held.items() if p.attacker == a), None)
            if post is not None and dist[post, nxt] <= 1:
                desired[post] = nxt
                continue
            reach = np.where(taken, np.inf, dist[:, nxt])
            d = int(np.argmin(reach))
            if reach[d] <= 1:
                desired[d] = nxt
                taken[d] = True
