"""Defender baselines the LP planners must beat: stay home, greedy pursuit, assignment."""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.optimize import linear_sum_assignment

from tournament import Arena, Observation, Strategy, Team
from tournament.moves import resolve_clashes, step_towards
from tournament.predictor import Situation
from tournament.strategies.attacker_models import KNOWN_LP_ATTACKS, LINE, SHORTEST, AttackerModels

_UNREACHABLE = 1e6


class Stay(Strategy):
    """Defenders stay where they start (the do-nothing baseline)."""

    name = "stay"
    teams = (Team.DEFENDER, Team.ATTACKER)

    def step(self, obs: Observation) -> np.ndarray:
        """Every unit stays."""
        return obs.own


class Greedy(Strategy):
    """Greedy pursuit: each defender steps towards the nearest active attacker (SPEC section 5).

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
    """

    name = "assign"
    teams = (Team.DEFENDER,)

    def __init__(self, target: Literal["intercept", "position"] = "intercept",
                 model: Literal["shortest", "line", "adaptive"] = "shortest",
                 memory: int = 3, known: Literal["none", "lp"] = "none",
                 cover: int = 0) -> None:
        if memory < 1:
            raise ValueError(f"memory must be at least 1 move, not {memory}")
        if cover < 0:
            raise ValueError(f"cover must be at least 0 moves, not {cover}")
        self.target = target
        self.model = model
        self.memory = memory
        self.known = known
        self.cover = cover
        if cover:
            from tournament.plugins import predictor_registry

            self.next_predictor = predictor_registry().create("g-alt")

    def start(self, arena: Arena, team: Team, rng: np.random.Generator) -> None:
        """Forget the previous match's sightings."""
        super().start(arena, team, rng)
        self.models = AttackerModels(arena, self.memory,
                                     KNOWN_LP_ATTACKS if self.known == "lp" else ())

    def predicted_path(self, sector: int) -> np.ndarray:
        """The attacker's predicted sectors from now until it enters the DZ."""
        hop = self.arena.next_towards_dz
        path = [int(sector)]
        while not self.arena.dz_mask[path[-1]] and hop[path[-1]] != path[-1]:
            path.append(int(hop[path[-1]]))
        return np.array(path)

    def path_of(self, a: int, sector: int, step: int) -> np.ndarray:
        """The predicted path of attacker ``a`` under this assignment's model."""
        models = self.models
        if self.model == "line" or (self.model == "adaptive" and models.fits(a, LINE)
                                   and not models.fits(a, SHORTEST)):
            return models.line_path(a, sector, step)
        return self.predicted_path(sector)

    def step(self, obs: Observation) -> np.ndarray:
        """Solve the assignment and step towards each defender's goal."""
        arena = self.arena
        if self.model != "shortest" or self.known != "none":
            self.models.update(obs)
        active = np.flatnonzero(obs.enemy_active)
        if len(active) == 0:
            return obs.own
        dist = arena.distances_from(obs.own, defenders=True)
        n_d = len(obs.own)
        cost = np.empty((n_d, len(active)))
        goals = np.empty((n_d, len(active)), dtype=np.int64)
        for j, a in enumerate(active):
            if self.target == "position":
                cost[:, j] = dist[:, obs.enemy[a]]
                goals[:, j] = obs.enemy[a]
                continue
            path = self.path_of(a, obs.enemy[a], obs.step)
            path = path[~arena.dz_mask[path]] if arena.dz_mask[path].any() else path
            if len(path) == 0:
                path = np.array([obs.enemy[a]])
            reach = dist[:, path]
            in_time = reach <= np.arange(len(path))[None, :]
            first = np.where(in_time.any(axis=1), np.argmax(in_time, axis=1), len(path) - 1)
            cost[:, j] = np.where(in_time.any(axis=1), first, _UNREACHABLE / 2 + reach[:, -1])
            goals[:, j] = path[first]
        cost = np.where(np.isfinite(cost), cost, _UNREACHABLE)
        rows, cols = linear_sum_assignment(cost)
        goal = obs.enemy[active[np.argmin(np.where(np.isfinite(dist[:, obs.enemy[active]]),
                                                   dist[:, obs.enemy[active]], _UNREACHABLE),
                                          axis=1)]]
        goal[rows] = goals[rows, cols]
        desired = step_towards(arena, obs.own, goal, defender=True)
        if self.cover:
            self._cover_next(obs, active, dist, desired)
        if self.known != "none":
            self._take_foretold(active, dist, desired)
        return resolve_clashes(obs.own, desired)

    def _cover_next(self, obs: Observation, active: np.ndarray, dist: np.ndarray,
                    desired: np.ndarray) -> None:
        """Put defenders on the likeliest next sectors of the attackers near the DZ."""
        arena = self.arena
        near = [a for a in active.tolist() if arena.dist_to_dz[obs.enemy[a]] <= self.cover
                and not self._modelled(a)]
        if not near:
            return
        near = np.array(near)
        situation = Situation(obs.enemy[near], Team.ATTACKER, enemy_prev=obs.enemy_prev[near],
                              own=obs.own)
        chance = self.next_predictor.predict_total(arena, situation, 1)[0]
        chance[arena.dz_mask] = 0.0  # closed to defenders: no interception there
        sectors = np.flatnonzero(chance > 0)
        gain = np.where(dist[:, sectors] <= 1, chance[sectors], 0.0)
        rows, cols = linear_sum_assignment(gain, maximize=True)
        for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
            if gain[r, c] > 0:
                desired[r] = sectors[c]

    def _modelled(self, a: int) -> bool:
        """Whether an LP model is still exact for attacker ``a`` or the line has fitted its
        moves: then the model, not the last line, says where it goes."""
        return ((self.known != "none" and self.models.may_foretell(a))
                or (self.model != "shortest" and self.models.consistent(a, LINE)))

    def _take_foretold(self, active: np.ndarray, dist: np.ndarray, desired: np.ndarray) -> None:
        """Send the nearest free defender onto each foretold next sector it can reach now."""
        taken = np.zeros(len(desired), dtype=bool)
        for a in active:
            nxt = self.models.foretold(int(a))
            if nxt is None:
                continue
            reach = np.where(taken, np.inf, dist[:, nxt])
            d = int(np.argmin(reach))
            if reach[d] <= 1:
                desired[d] = nxt
                taken[d] = True
