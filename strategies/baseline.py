"""Defender baselines the LP planners must beat: stay home, greedy pursuit, assignment."""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.optimize import linear_sum_assignment

from tournament import Observation, Strategy, Team
from tournament.moves import resolve_clashes, step_towards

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

    Each active attacker is predicted to take a shortest path into the DZ. With
    ``target = "intercept"`` the cost of sending a defender after an attacker is the first step
    k of that path at which the defender can be at the path's k-th sector in time (the
    predicted intercept point, where it then heads); with ``target = "position"`` it is the
    distance to the attacker's current sector. Defenders left over chase the nearest attacker.

    Parameters:
        target: "intercept" (predicted intercept points) or "position" (current positions).
    """

    name = "assign"
    teams = (Team.DEFENDER,)

    def __init__(self, target: Literal["intercept", "position"] = "intercept") -> None:
        self.target = target

    def predicted_path(self, sector: int) -> np.ndarray:
        """The attacker's predicted sectors from now until it enters the DZ."""
        hop = self.arena.next_towards_dz
        path = [int(sector)]
        while not self.arena.dz_mask[path[-1]] and hop[path[-1]] != path[-1]:
            path.append(int(hop[path[-1]]))
        return np.array(path)

    def step(self, obs: Observation) -> np.ndarray:
        """Solve the assignment and step towards each defender's goal."""
        arena = self.arena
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
            path = self.predicted_path(obs.enemy[a])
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
        return resolve_clashes(obs.own, desired)
