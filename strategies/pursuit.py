"""Pursuit: defenders chase attackers by the values of a solved one-on-one capture game."""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.sparse as sp

from tournament import Arena, Observation, Strategy, Team
from tournament.game.moves import resolve_clashes
from tournament.planning.feedback import moves, route_kernel
from tournament.planning.lag import LAGS, OrdersInFlight
from tournament.planning.lp_model import team_graph

MAX_SECTORS = 1024
"""The largest arena pursuit plays on: its table holds a value per pair of sectors."""
CONVERGED = 1e-9
"""Value iteration stops once no value changes by more than this."""
MAX_ITERATIONS = 2000
"""And at the latest after this many sweeps (the values are then lower bounds)."""


def _crossings(arena: Arena) -> tuple[np.ndarray, ...]:
    """(defender from, defender to, attacker from, attacker to) of every pair of moves that
    meet half-way (the same midpoint: swapping sectors, or crossing diagonally)."""
    width = 2 * arena.width + 1
    pairs = []
    for team in (Team.DEFENDER, Team.ATTACKER):
        src, dst = moves(arena, team)
        keep = src != dst
        src, dst = src[keep], dst[keep]
        key = (arena.rows[src] + arena.rows[dst]) * width + arena.cols[src] + arena.cols[dst]
        pairs.append((src, dst, key))
    (d_src, d_dst, d_key), (a_src, a_dst, a_key) = pairs
    order = np.argsort(a_key, kind="stable")
    a_src, a_dst, a_key = a_src[order], a_dst[order], a_key[order]
    lo = np.searchsorted(a_key, d_key, side="left")
    hi = np.searchsorted(a_key, d_key, side="right")
    count = hi - lo
    which = np.repeat(np.arange(len(d_key)), count)
    at = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count) + lo[which]
    d0, d1, a0, a1 = d_src[which], d_dst[which], a_src[at], a_dst[at]
    apart = d0 != a0  # a defender and an attacker in one sector were intercepted already
    return d0[apart], d1[apart], a0[apart], a1[apart]


def capture_values(arena: Arena, kernel: sp.csr_matrix) -> tuple[np.ndarray, ...]:
    """The one-on-one capture game against an attacker that moves by ``kernel``, solved by
    value iteration: (V, W, d, d', a, a', P[a, a'], [sweeps]).

    V[d, a] is the probability that a defender at d, moving optimally and seeing the
    attacker at a every step, intercepts it before it gets into the DZ, under the arena's
    rules (docs/game.md: both end a step in one sector, or in neighbouring ones under
    ``capture = "adjacent"``, or meet half-way under ``swap_intercepts``). W[d', a] is the
    value of moving to d' while the attacker at a makes its move, half-way meetings left out:
    the defender's move d -> d' meets the attacker's a -> a' half-way, with chance
    P[a, a'], in each of the listed crossings (sorted by d)."""
    n = arena.n_sectors
    out = team_graph(arena, Team.DEFENDER).tables[0]
    ok = arena.defender_mask
    sectors = np.arange(n)
    caught = np.zeros((n, n), dtype=bool)
    caught[sectors[ok], sectors[ok]] = True
    if arena.rules.capture == "adjacent":
        caught |= ok[:, None] & (arena.grid_gap(sectors[:, None], sectors[None, :]) == 1) \
            & ~arena.obstacle_mask[None, :]
    settled = caught | arena.dz_mask[None, :] | ~ok[:, None]  # values that never change
    if arena.rules.swap_intercepts:
        d0, d1, a0, a1 = _crossings(arena)
        slot = np.argmax(out[:, d0] == d1[None, :], axis=0)
    else:
        d0 = d1 = a0 = a1 = slot = np.zeros(0, dtype=np.int64)
    chance = np.asarray(kernel[a0, a1]).ravel() if len(a0) else np.zeros(0)
    value = caught.astype(np.float64)
    iterations = 0
    while iterations < MAX_ITERATIONS:
        iterations += 1
        onward = np.asarray(kernel @ value.T).T  # W[d', a] = sum_a' P[a, a'] V[d', a']
        best = np.full((n, n), -np.inf)
        for s in range(out.shape[0]):
            q = onward[out[s]]
            mine = slot == s
            q[d0[mine], a0[mine]] += chance[mine] * (1.0 - value[d1[mine], a1[mine]])
            np.maximum(best, q, out=best)
        new = np.where(settled, value, np.minimum(best, 1.0))
        change = float(np.abs(new - value).max())
        value = new
        if change < CONVERGED:
            break
    onward = np.asarray(kernel @ value.T).T
    return value, onward, d0, d1, a0, a1, chance, np.array([iterations])


class Pursuit(Strategy):
    """Chase by a solved capture game.

    Beyond the thesis, for play with latency too. Each defender is paired with one attacker
    (``scipy`` assignment, most total capture probability) and moves as the one-on-one
    capture game says (``capture_values``, solved once per arena by value iteration),
    against an attacker modelled as a walk into the DZ (the ``g-route`` G, ``wander`` its
    chance of a sideways step). Where the attacker is not known exactly, the move maximises
    the value averaged over where it may be (QMDP: Littman, Cassandra and Kaelbling 1995).
    With ``lag = "orders"`` (``tournament.planning.lag``) each defender moves from where its last
    order takes it, and an attacker seen ``k`` orders late is taken to have made ``lead``
    (k - 1) moves of the walk since: on the Cornell engine with latency (section 5.2) the
    thesis's LP defense re-sends robots and they stall; on the simple engine nothing lags
    and ``lag`` changes nothing. A defender with no chance at any attacker closes in on
    the nearest.

    Parameters:
        wander: the modelled attackers' chance of a sideways step (``scripted``'s: 0.3).
        lag: "orders" (default) or "none" (plan from the defenders as seen).
        lead: moves of the walk per step of lag (1: the attackers have moved on as late as
            they are seen).
    """

    name = "pursuit"
    teams = (Team.DEFENDER,)

    def __init__(self, wander: float = 0.3, lag: Literal["none", "orders"] = "orders",
                 lead: float = 1.0) -> None:
        if not 0.0 <= wander <= 1.0:
            raise ValueError(f"wander must be in [0, 1], not {wander}")
        if lag not in LAGS:
            raise ValueError(f"unknown lag compensation {lag!r}: {' or '.join(LAGS)}")
        if not 0.0 <= lead <= 10.0:
            raise ValueError(f"lead must be from 0 to 10 moves per step of lag, not {lead}")
        self.wander, self.lag, self.lead = float(wander), lag, float(lead)
        import scipy.optimize  # noqa: F401 -- loaded here, not in a step (start-up stays fast)

    def check_arena(self, arena: Arena, max_steps: int) -> str | None:
        """Pursuit's table grows with the square of the arena."""
        if arena.n_sectors > MAX_SECTORS:
            return (f"pursuit plays on arenas of at most {MAX_SECTORS} sectors; arena "
                    f"{arena.name!r} has {arena.n_sectors}")
        return None

    def start(self, arena: Arena, team: Team, rng: np.random.Generator) -> None:
        """Solve (or look up) the capture game of this arena and forget the last orders."""
        super().start(arena, team, rng)
        problem = self.check_arena(arena, arena.max_steps)
        if problem:
            raise ValueError(problem)
        self.kernel = route_kernel(arena, self.wander)
        values = arena.cached(("pursuit", self.wander, arena.rules.capture,
                               arena.rules.swap_intercepts),
                              lambda: capture_values(arena, self.kernel))
        self.value, self.onward, *crossings, iterations = values
        self.crossings, self.iterations = tuple(crossings), int(iterations[0])
        self.out = team_graph(arena, Team.DEFENDER).tables[0]
        self.orders = OrdersInFlight()

    def step(self, obs: Observation) -> np.ndarray:
        """Pair defenders with attackers and take each one's best move in its game."""
        seen = np.asarray(obs.own, dtype=np.int64)
        own, late = (self.orders.plan_from(self.arena, seen) if self.lag == "orders"
                     else (seen, 0.0))
        active = np.flatnonzero(obs.enemy_active)
        if len(active) == 0:
            moves_ = own
        else:
            moves_ = self._chase(own, np.asarray(obs.enemy)[active], round(self.lead * late))
        if self.lag != "orders":
            return moves_
        # a unit whose order was lost is planned from where it is seen, which may be where
        # another's order takes it: orders must not clash as the units are seen
        return self.orders.remember(resolve_clashes(seen, moves_))

    def belief(self, enemy: np.ndarray, moves_on: int) -> np.ndarray:
        """(attackers, sectors): where each attacker may be after ``moves_on`` moves."""
        belief = np.zeros((len(enemy), self.arena.n_sectors))
        belief[np.arange(len(enemy)), enemy] = 1.0
        for _ in range(moves_on):
            belief = np.asarray(self.kernel.T @ belief.T).T
        return belief

    def option_values(self, here: int, belief: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A defender at ``here``: its legal next sectors and, per attacker, the capture value
        of each (averaged over the attacker's belief)."""
        options = np.unique(self.out[:, here])
        options = options[self.arena.defender_mask[options]] if self.arena.defender_mask[here] \
            else np.array([here])
        values = belief @ self.onward[options].T
        d0, d1, a0, a1, chance = self.crossings
        lo, hi = np.searchsorted(d0, [here, here + 1])
        if hi > lo:
            col = np.searchsorted(options, d1[lo:hi])
            gain = chance[lo:hi] * (1.0 - self.value[d1[lo:hi], a1[lo:hi]])
            np.add.at(values.T, col, (belief[:, a0[lo:hi]] * gain).T)
        return options, values

    def _chase(self, own: np.ndarray, enemy: np.ndarray, moves_on: int) -> np.ndarray:
        belief = self.belief(enemy, moves_on)
        dist = self.arena.distances_from(enemy, defenders=True)  # (attackers, sectors)
        top = float(np.max(dist[np.isfinite(dist)], initial=1.0)) + 1.0
        dist = np.where(np.isfinite(dist), dist, top) / top
        value = np.zeros((len(own), len(enemy)))
        choice = np.zeros((len(own), len(enemy)), dtype=np.int64)
        for d, here in enumerate(own.tolist()):
            options, values = self.option_values(here, belief)
            # of equal chances (none, far away), the move that closes in most
            pick = np.argmax(values - 1e-6 * dist[:, options], axis=1)
            value[d] = values[np.arange(len(enemy)), pick]
            choice[d] = options[pick]
        from scipy.optimize import linear_sum_assignment

        rows, cols = linear_sum_assignment(value - 1e-9 * dist[:, own].T, maximize=True)
        desired = own.copy()
        desired[rows] = choice[rows, cols]
        spare = np.setdiff1d(np.arange(len(own)), rows)
        desired[spare] = choice[spare, np.argmax(value[spare], axis=1)]
        return resolve_clashes(own, desired)
