"""Zone guard: defenders hold the low-energy zone and meet attackers where they will enter it."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from tournament import Decision, Observation, Strategy, Team, resolve_clashes, step_towards


class ZoneGuard(Strategy):
    """Defenders wait on the low-energy zone (thesis 4.3.8) and meet attackers at its edge.

    Each active attacker is predicted to follow a shortest path into the DZ; the first sector
    of that path inside the low-energy zone (or, failing one, the last before the DZ) is
    where it will be met. Defenders are assigned to those meeting points by
    ``linear_sum_assignment`` on distance and step towards them; a defender left over stays.

    Parameters:
        reach: attackers farther than this many moves from the DZ are ignored.
    """

    name = "zone-guard"
    teams = (Team.DEFENDER,)

    def __init__(self, reach: int = 12) -> None:
        if reach < 1:
            raise ValueError(f"reach must be at least 1, not {reach}")
        self.reach = reach

    def meeting_point(self, sector: int) -> int:
        """Where an attacker at ``sector`` is predicted to enter the low-energy zone."""
        arena = self.arena
        here = int(sector)
        while not arena.dz_mask[here]:
            if arena.lz_mask[here]:
                return here
            nxt = int(arena.next_towards_dz[here])
            if arena.dz_mask[nxt] or nxt == here:
                return here
            here = nxt
        return here

    def step(self, obs: Observation) -> Decision:
        """Assign defenders to meeting points and move towards them."""
        arena = self.arena
        near = obs.enemy_active & (arena.dist_to_dz[obs.enemy] <= self.reach)
        if not near.any():
            return Decision(obs.own, {"guarding": 0})
        points = np.array([self.meeting_point(s) for s in obs.enemy[near]])
        cost = arena.distances_from(obs.own, defenders=True)[:, points]
        cost = np.where(np.isfinite(cost), cost, 1e6)
        rows, cols = linear_sum_assignment(cost)
        goal = np.array(obs.own)
        goal[rows] = points[cols]
        moves = step_towards(arena, obs.own, goal, defender=True)
        return Decision(resolve_clashes(obs.own, moves), {"guarding": len(rows)})
