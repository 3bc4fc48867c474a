"""The thesis's receding-horizon LP planners for defense (section 4.3) and attack (section 4.4)."""

from __future__ import annotations

import time
from typing import Any, Literal

import numpy as np

from tournament import Decision, Observation, Strategy, Team
from tournament.game.arena import Arena
from tournament.limits import MAX_HORIZON
from tournament.planning.lag import LAGS, OrdersInFlight
from tournament.planning.lp_backends import BACKENDS, Solution, solve_step
from tournament.planning.lp_model import REDUCTIONS, TIES, team_graph
from tournament.planning.predictor import Predictor, Situation
from tournament.planning.rounding import round_first_move
from tournament.plugins.manager import shared_predictor_registry

Backend = Literal["auto", "glop", "highs", "flow", "milp"]
Model = Literal["aggregate", "per-unit"]
Reduction = Literal["bounds", "reach", "none"]
Ties = Literal["perturb", "solver"]


def _predictor(spec: str, enemy: Team) -> Predictor:
    """The predictor of ``spec``, refused unless it predicts ``enemy``."""
    predictor = shared_predictor_registry().create(spec)
    if enemy not in predictor.teams:
        raise ValueError(f"predictor {spec!r} cannot predict {enemy.value}s")
    return predictor


def _scaled(dist: np.ndarray) -> np.ndarray:
    """Distances in moves as fractions of the largest finite one (unreachable: 1)."""
    finite = np.isfinite(dist)
    top = max(float(dist[finite].max()) if finite.any() else 1.0, 1.0)
    return np.where(finite, dist / top, 1.0)


def attacker_routes(arena: Arena, attackers: np.ndarray) -> np.ndarray:
    """The sectors outside the DZ of each attacker's shortest route to it (its position
    included), all attackers together."""
    step = arena.next_towards_dz
    here = np.asarray(attackers, dtype=np.int64)
    route = [here]
    for _ in range(arena.n_sectors):
        nxt = step[here]
        moving = (nxt != here) & ~arena.dz_mask[nxt]
        if not moving.any():
            break
        here = nxt[moving]
        route.append(here)
    return np.unique(np.concatenate(route))


RECOMMENDED_ATTACK = (
    'lp-attack:horizon=8,predictor="g-combined:first=g-attack,second=g-velocity",w_togo=0.3'
)
"""The stronger LP attack of docs/findings/stronger-attacks.md (cost-to-go, (4.58)'s even
mean of two predictors); the one ``assign:known=lp`` models (``share=0.15`` beats the
thesis's against more defenders)."""


class _LPPlanner(Strategy):
    """Shared receding-horizon loop: predict, build the reduced LP, solve, round u*[0]."""

    horizon: int
    model: str
    backend: str
    reduction: str
    ties: str
    predictor: Predictor

    lag: str = "none"
    lead: float = 3.0
    _orders: OrdersInFlight

    def start(self, arena: Arena, team: Team, rng: np.random.Generator) -> None:
        """Keep the arena, team and generator; forget the orders of a previous match."""
        super().start(arena, team, rng)
        self._orders = OrdersInFlight()

    def own_positions(self, obs: Observation) -> tuple[np.ndarray, int]:
        """Where to plan own units from, and how many stages ahead of what is seen the enemy
        is (0 without lag).

        ``lag = "none"``: as seen. ``lag = "orders"``: seen k orders late (the state and the
        orders both travel), each unit is planned from where the last order sent takes it
        (``OrdersInFlight.plan_from``), and the enemy, seen as late, is predicted from
        ``lead`` times k - 1 stages further on (k the median over the last
        ``tournament.planning.lag.LAG_MEMORY`` steps)."""
        seen = np.asarray(obs.own, dtype=np.int64)
        if self.lag != "orders":
            return seen, 0
        own, late = self._orders.plan_from(self.arena, seen)
        return own, round(self.lead * late)

    def remember(self, moves: np.ndarray) -> np.ndarray:
        """Keep the orders sent (for ``own_positions``, with lag compensation) and return
        them."""
        return self._orders.remember(moves) if self.lag == "orders" else moves

    @property
    def uses_oracle(self) -> bool:
        """Whether the predictor reads the enemy's script (``known-path``)."""
        return bool(getattr(self.predictor, "needs_oracle", False))

    def check_arena(self, arena: Arena, max_steps: int) -> str | None:
        """A horizon longer than the match plans stages that are never played."""
        if self.horizon > max_steps:
            return (f"horizon {self.horizon} is longer than a match on arena {arena.name!r} "
                    f"({max_steps} steps)")
        return None

    def _check_common(self, horizon: int, backend: str, reduction: str, ties: str,
                      lag: str = "none", lead: float = 3.0) -> None:
        if lag not in LAGS:
            raise ValueError(f"unknown lag compensation {lag!r}: {' or '.join(LAGS)}")
        if not 0 <= lead <= MAX_HORIZON:
            raise ValueError(f"lead must be from 0 to {MAX_HORIZON}, not {lead}")
        self.lag, self.lead = lag, float(lead)
        if not 1 <= horizon <= MAX_HORIZON:
            raise ValueError(f"horizon must be from 1 to {MAX_HORIZON}, not {horizon}")
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}")
        if reduction not in REDUCTIONS:
            raise ValueError(f"unknown reduction {reduction!r}")
        if ties not in TIES:
            raise ValueError(f"unknown tie rule {ties!r}: {' or '.join(TIES)}")
        self.reduction, self.ties = reduction, ties

    def solve(
        self,
        starts: list[np.ndarray],
        rewards: list[np.ndarray],
        l1_targets: list[np.ndarray] | None = None,
    ) -> Solution:
        """One LP (or flow) solve for the given types, with the chosen exact reduction."""
        return self._solve(starts, rewards, l1_targets, self.reduction)

    def _solve(self, starts, rewards, l1_targets, reduction: str) -> Solution:
        return solve_step(self.arena, self.team, self.horizon, starts, rewards,
                          backend=self.backend, reduction=reduction, ties=self.ties,
                          l1_targets=l1_targets)

    def plan(
        self,
        positions: np.ndarray,
        rewards: list[np.ndarray],
        l1_targets: list[np.ndarray] | None,
        figures: dict[str, Any],
    ) -> np.ndarray:
        """Solve, round the first move and fill in the step's figures."""
        if self.model == "aggregate":
            starts, unit_type = [positions], np.zeros(len(positions), dtype=np.int64)
        else:
            starts = [positions[j : j + 1] for j in range(len(positions))]
            unit_type = np.arange(len(positions))
        solution = self.solve(starts, rewards, l1_targets)
        t0 = time.perf_counter()
        src, dst = team_graph(self.arena, self.team).arcs
        score = rewards[0][0] if len(rewards) == 1 else np.sum([r[0] for r in rewards], axis=0)
        moves = round_first_move(positions, src, dst, solution.u0, unit_type, score)
        figures.update(
            build_s=solution.build_s,
            solve_s=solution.solve_s,
            round_s=time.perf_counter() - t0,
            variables=solution.variables,
            constraints=solution.constraints,
            objective=solution.objective,
            integral=solution.integral,
            status=solution.status,
            proven=solution.proven,
            backend=solution.backend or "bound",  # "bound": proven, no solver called
            reduction=self.reduction,
        )
        return moves


def _check_togo(w_togo: float, objective: str) -> float:
    if not np.isfinite(w_togo) or w_togo < 0:
        raise ValueError(f"w_togo must be a non-negative number, not {w_togo}")
    if w_togo and objective == "l1":
        raise ValueError("the l1 objective (3.47) has no cost-to-go term: use w_togo=0")
    return float(w_togo)


class LPDefense(_LPPlanner):
    """Receding-horizon LP defense, (4.16) (section 4.3.7) and its variants.

    Every step: predict the attackers over N_p stages with the predictor (3.26), solve the LP
    relaxation maximising the defenders' overlap with the predicted attackers, the DZ closed
    to defenders (4.6), round the first move as in 4.3.5 and apply only it (4.3.6).

    Parameters:
        predictor: the enemy predictor spec (default g-alt with n_dsn = 6, as in chapter 5).
        horizon: N_p, the optimisation and prediction horizon (thesis: 6).
        w_a: weight of the attackers' predicted occupancy (4.19).
        w_lz: weight of the low-energy zone (4.22); the thesis's Figure 5.7 uses 0.95 / 0.05.
        model: "aggregate", one resource type for all defenders (4.16), or "per-unit", one
            type per defender (4.10), defender j aiming at active attacker j (mod their count)
            as the pairing of (4.8) does, with no coupling between defenders.
        objective: "inner", the inner product of (4.16), or "l1", the l1 distance with slack
            variables of (3.47).
        backend: "auto" (default: GLOP, or the exact min-cost flow for an LP of over
            ``AUTO_FLOW_NODES`` sector-stages, where GLOP is slow;
            ``tournament.planning.lp_backends``),
            "glop" (OR-Tools GLOP), "highs" (scipy HiGHS), "flow" (exact min-cost flow, inner
            objective only) or "milp" (the mixed-integer problem (4.8), SCIP).
        reduction: exact reductions of the LP (``tournament.planning.lp_model``): "bounds" (default:
            only the reachable sector-stages some optimal solution may use), "reach" (the
            reachable ones; the l1 objective allows no more) or "none" (the whole arena at
            every stage).
        ties: "perturb" (default), the documented tie rule of ``tournament.planning.lp_model``, so
            that every backend returns the same plan, or "solver", the thesis's objective
            exactly, equally good plans chosen by the solver.
        w_togo: weight of the cost-to-go (not in the thesis; 0 keeps (4.16) unchanged): at
            stage N_p each defender is charged w_togo times its distance (in moves, as a
            fraction of the arena's largest) to the nearest sector of an active attacker's
            shortest route to the DZ, which that attacker must still cross; so defenders
            that see no predicted attacker within N_p stages still close in.
        lag: "none" (the thesis: plan from the units as seen) or "orders": plan from where
            the orders sent last step take them, and predict the enemy from further on by
            ``lead`` stages per step the observations lag behind the orders
            (``own_positions``). On the Cornell engine the state arrives late, so a planner
            that trusts what it sees re-sends robots and they stall; on the simple engine the
            two are the same.
        lead: stages ahead per step of lag (with lag=orders). The enemy has moved on by one
            stage per step of lag; aiming further along its predicted path measured better
            (on thesis-300 against scripted, latency 0.5, 60 seeds: 1.98 interceptions of 3
            with 1, 2.32 with 2, 2.45 with 3, 2.48 with 4, 2.25 with 6, 1.35 uncompensated;
            measured before the lag estimate took a median, with which 3 gives 2.37-2.47,
            and 2.52 with ``predictor="g-alt:n_dsn=5"`` over 400 seeds: docs/findings/lag.md).
    """

    name = "lp-defense"
    teams = (Team.DEFENDER,)

    def __init__(
        self,
        predictor: str = "g-alt:n_dsn=6",
        horizon: int = 6,
        w_a: float = 1.0,
        w_lz: float = 0.0,
        model: Model = "aggregate",
        objective: Literal["inner", "l1"] = "inner",
        backend: Backend = "auto",
        reduction: Reduction = "bounds",
        ties: Ties = "perturb",
        w_togo: float = 0.0,
        lag: Literal["none", "orders"] = "none",
        lead: float = 3.0,
    ) -> None:
        self._check_common(horizon, backend, reduction, ties, lag, lead)
        self.w_togo = _check_togo(w_togo, objective)
        if objective == "l1" and reduction == "bounds":
            self.reduction = "reach"  # the bounds reduction is exact for the inner objective only
        if w_a < 0 or w_lz < 0:
            raise ValueError(f"weights must be non-negative, not w_a={w_a}, w_lz={w_lz}")
        if objective == "l1" and w_lz > 0:
            raise ValueError("the l1 objective (3.47) has no low-energy-zone term: use w_lz=0")
        if objective == "l1" and backend == "flow":
            raise ValueError("the flow backend solves the inner objective only")
        self.predictor = _predictor(predictor, Team.ATTACKER)
        self.horizon, self.w_a, self.w_lz = horizon, w_a, w_lz
        self.model, self.objective, self.backend = model, objective, backend

    def step(self, obs: Observation) -> Decision:
        """Predict, plan over N_p stages, apply the rounded first move."""
        active = np.flatnonzero(obs.enemy_active)
        if len(active) == 0:
            return Decision(obs.own, {"status": "idle"})
        t0 = time.perf_counter()
        own, lead = self.own_positions(obs)
        situation = Situation(obs.enemy[active], Team.ATTACKER,
                              enemy_prev=obs.enemy_prev[active], own=own, units=active,
                              oracle=self.enemy_script)
        if self.model == "aggregate":
            targets = [self.predictor.predict_total(self.arena, situation,
                                                    self.horizon + lead)[lead:]]
        else:
            prediction = self.predictor.predict(self.arena, situation, self.horizon + lead)
            targets = [prediction[lead:, j % len(active)] for j in range(len(obs.own))]
        figures: dict[str, Any] = {"predict_s": time.perf_counter() - t0}
        if self.w_lz:
            lz = self.w_lz * self.arena.lz_mask
            rewards = [self.w_a * e + lz[None, :] for e in targets]
        else:
            rewards = [self.w_a * e if self.w_a != 1.0 else e for e in targets]
        if self.w_togo:
            route = attacker_routes(self.arena, obs.enemy[active])
            togo = _scaled(self.arena.distances_from(route, defenders=True).min(axis=0))
            rewards = [r.copy() for r in rewards]
            for r in rewards:
                r[-1] -= self.w_togo * togo
        moves = self.plan(own, rewards,
                          targets if self.objective == "l1" else None, figures)
        return Decision(self.remember(moves), figures)


class LPAttack(_LPPlanner):
    """Receding-horizon LP attack, (4.27) (section 4.4).

    Every step: predict the defenders (default with the attack feedback matrix, 4.5.3),
    solve the LP relaxation minimising -(w_dz X_dz - w_d X_d)^T X_a (4.25) over N_p stages,
    round the first move as in 4.4.2 and apply only it (4.4.3). An attacker in the DZ has
    infiltrated and stays there; inactive attackers are not planned.

    Parameters:
        predictor: the defender predictor spec (default g-attack).
        horizon: N_p (thesis: 6).
        w_dz: weight of being in the DZ (thesis: 0.01).
        w_d: weight of meeting the predicted defenders (thesis: 0.99).
        stage_weights: "all" stages carry w_dz, or only the first and last ("ends", Figure
            5.6), the others then using w_dz = 0 and w_d = 1.
        model: "aggregate" (one type for all attackers) or "per-unit" (one per attacker).
        backend: "auto", "glop", "highs", "flow" or "milp", as for lp-defense.
        reduction: "bounds", "reach" or "none", as for lp-defense.
        ties: "perturb" or "solver", as for lp-defense.
        w_togo: weight of the cost-to-go (not in the thesis; 0 keeps (4.27) unchanged): at
            stage N_p each attacker is charged w_togo times its distance to the DZ (in moves,
            as a fraction of the arena's largest), so an attacker with no defender or DZ
            within N_p stages still heads for the DZ.
        lag: lag compensation, as for lp-defense.
        lead: as for lp-defense.
    """

    name = "lp-attack"
    teams = (Team.ATTACKER,)

    def __init__(
        self,
        predictor: str = "g-attack",
        horizon: int = 6,
        w_dz: float = 0.01,
        w_d: float = 0.99,
        stage_weights: Literal["all", "ends"] = "all",
        model: Model = "aggregate",
        backend: Backend = "auto",
        reduction: Reduction = "bounds",
        ties: Ties = "perturb",
        w_togo: float = 0.0,
        lag: Literal["none", "orders"] = "none",
        lead: float = 3.0,
    ) -> None:
        self._check_common(horizon, backend, reduction, ties, lag, lead)
        self.w_togo = _check_togo(w_togo, "inner")
        if w_dz < 0 or w_d < 0:
            raise ValueError(f"weights must be non-negative, not w_dz={w_dz}, w_d={w_d}")
        self.predictor = _predictor(predictor, Team.DEFENDER)
        self.horizon, self.w_dz, self.w_d = horizon, w_dz, w_d
        self.stage_weights, self.model, self.backend = stage_weights, model, backend

    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        """(w_dz, w_d) per stage 1..N_p."""
        w_dz = np.full(self.horizon, self.w_dz)
        w_d = np.full(self.horizon, self.w_d)
        if self.stage_weights == "ends" and self.horizon > 2:
            w_dz[1:-1] = 0.0
            w_d[1:-1] = 1.0
        return w_dz, w_d

    def step(self, obs: Observation) -> Decision:
        """Predict the defenders, plan over N_p stages, apply the rounded first move."""
        active = np.flatnonzero(obs.own_active)
        own, lead = self.own_positions(obs)
        out = own.copy()
        if len(active) == 0:
            return Decision(out, {"status": "idle"})
        t0 = time.perf_counter()
        defenders = self.predictor.predict_total(
            self.arena,
            Situation(obs.enemy, Team.DEFENDER, enemy_prev=obs.enemy_prev,
                      own=own[active], oracle=self.enemy_script),
            self.horizon + lead,
        )[lead:]
        figures: dict[str, Any] = {"predict_s": time.perf_counter() - t0}
        w_dz, w_d = self.weights()
        dz = self.arena.dz_mask.astype(np.float64)
        reward = w_dz[:, None] * dz[None, :] - w_d[:, None] * defenders
        if self.w_togo:
            reward[-1] -= self.w_togo * _scaled(self.arena.dist_to_dz)
        count = 1 if self.model == "aggregate" else len(active)
        out[active] = self.plan(out[active], [reward] * count, None, figures)
        return Decision(self.remember(out), figures)
