"""The dlp project's distributed LP defense (docs/strategies.md): every defender plans alone."""

from __future__ import annotations

import time
from typing import Any, Literal

import numpy as np

from tournament import Decision, Observation, Team
from tournament.game.moves import resolve_clashes
from tournament.planning.predictor import Situation

from .lp import Backend, Reduction, Ties, _LPPlanner, _predictor


class DistributedDefense(_LPPlanner):
    """Distributed receding-horizon LP defense, each defender planning for itself (dlp).

    As the dlp project plays it: each defender solves its own aggregate LP (4.16) over
    itself and the defenders it senses, predicting the attackers it senses (or all of
    them), and applies only its own first move.

    Not in the thesis: the thesis's LP is centralised (one planner for the team). Defenders
    decide in unit order and exchange their next positions, so a defender whose first move
    is a sector an earlier one takes stays instead (``resolve_clashes``). The objective is
    dlp's: w_a times the predicted attackers plus w_lz times the base reference sectors (the
    arena's low-energy zone), both rewarded.

    Parameters:
        predictor: the enemy predictor spec (default g-alt with n_dsn = 6).
        horizon: N_p (dlp: Tp = 4).
        w_a: weight of the attackers' predicted occupancy (dlp: 0.99).
        w_lz: weight of the base reference sectors (dlp: 0.01).
        radius: sensing radius in moves on the open grid (Chebyshev with 8 neighbours): the
            defenders and (with ``sense = "local"``) attackers a defender plans with. dlp does
            not state its radius; 2 is ours.
        sense: "all" (every active attacker is predicted) or "local" (only sensed ones; a
            defender that senses none and has no base reward stays).
        backend: as for lp-defense.
        reduction: as for lp-defense.
        ties: as for lp-defense.
    """

    name = "dlp-defense"
    teams = (Team.DEFENDER,)

    def __init__(
        self,
        predictor: str = "g-alt:n_dsn=6",
        horizon: int = 4,
        w_a: float = 0.99,
        w_lz: float = 0.01,
        radius: int = 2,
        sense: Literal["all", "local"] = "all",
        backend: Backend = "auto",
        reduction: Reduction = "bounds",
        ties: Ties = "perturb",
    ) -> None:
        self._check_common(horizon, backend, reduction, ties)
        if w_a < 0 or w_lz < 0:
            raise ValueError(f"weights must be non-negative, not w_a={w_a}, w_lz={w_lz}")
        if radius < 0:
            raise ValueError(f"radius must be at least 0, not {radius}")
        self.predictor = _predictor(predictor, Team.ATTACKER)
        self.horizon, self.w_a, self.w_lz = horizon, w_a, w_lz
        self.radius, self.sense, self.backend = radius, sense, backend
        self.model = "aggregate"

    def step(self, obs: Observation) -> Decision:
        """Every defender in turn: sense, predict, solve its own LP, keep its first move."""
        own = np.asarray(obs.own, dtype=np.int64)
        active = np.flatnonzero(obs.enemy_active)
        if len(active) == 0:
            return Decision(own, {"status": "idle"})
        lz = self.w_lz * self.arena.lz_mask
        wanted = own.copy()
        times, solver_s, variables = [], 0.0, 0
        for i, here in enumerate(own.tolist()):
            t0 = time.perf_counter()
            near = np.flatnonzero(self.arena.grid_gap(here, own) <= self.radius)
            team = np.concatenate([[i], near])
            team = team[np.r_[True, team[1:] != i]]  # itself first, once
            seen = active if self.sense == "all" else active[
                self.arena.grid_gap(here, obs.enemy[active]) <= self.radius]
            if not len(seen) and not self.w_lz:  # nothing to plan for: it stays
                times.append(time.perf_counter() - t0)
                continue
            reward = np.broadcast_to(lz, (self.horizon, self.arena.n_sectors)).copy()
            if len(seen):
                reward += self.w_a * self.predictor.predict_total(
                    self.arena,
                    Situation(obs.enemy[seen], Team.ATTACKER, enemy_prev=obs.enemy_prev[seen],
                              own=own[team], units=seen, oracle=self.enemy_script),
                    self.horizon)
            figures: dict[str, Any] = {}
            wanted[i] = self.plan(own[team], [reward], None, figures)[0]
            solver_s += figures.get("solve_s", 0.0)
            variables += figures.get("variables", 0)
            times.append(time.perf_counter() - t0)
        moves = resolve_clashes(own, wanted)  # the earlier defender keeps a contested sector
        return Decision(moves, {"time_per_defender_s": float(np.mean(times)),
                                "time_per_defender_max_s": float(np.max(times)),
                                "solve_s": solver_s, "variables": variables,
                                "status": "optimal"})
