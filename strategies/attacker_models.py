"""What a defender learns of each attacker from its moves: which prediction model foretells it."""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

from tournament import Arena, Observation, Team
from tournament.game.moves import step_to_point
from tournament.plugins.registry import instantiate
from tournament.variant import parse_variant

from .lp import RECOMMENDED_ATTACK, LPAttack
from .scripted import line_points

KNOWN_LP_ATTACKS = ("lp-attack", RECOMMENDED_ATTACK)
"""The LP attacks ``known = "lp"`` models: the thesis's and the stronger one
(``RECOMMENDED_ATTACK``)."""

SHORTEST, LINE = 0, 1


class AttackerModels:
    """Per attacker, which prediction models foretold its moves.

    Models: the shortest path into the DZ (``Arena.next_towards_dz``); the RoboFlag drill's
    line (section 4.2: straight from where the attacker was first seen to the DZ centre, one
    sector per step); and each ``known`` LP attack, planned from the board as the defenders
    see it (every unit's sector now and one step earlier, which is all such a planner uses
    on the simple engine). The path models' record is whether they foretold each of the
    attacker's last ``memory`` moves; an LP model is exact for an attacker while it has
    foretold every one of its moves so far. A planner no active attacker is still exact for
    is no longer run.
    """

    def __init__(self, arena: Arena, memory: int, known: Sequence[str] = ()) -> None:
        self.arena = arena
        self.memory = memory
        self.planners = []
        for spec in known:
            planner = instantiate(LPAttack, parse_variant(spec), "strategy")
            planner.start(arena, Team.ATTACKER, np.random.default_rng(0))
            self.planners.append(planner)
        self.origin: np.ndarray | None = None
        self.next: list[np.ndarray | None] = []

    def update(self, obs: Observation, foretold: list[np.ndarray | None] | None = None
               ) -> None:
        """Score every model's prediction of the moves just seen, then foretell the next
        (or take ``foretold``: what the LP models foretell from this very observation, as
        a forecast of the match played forward found)."""
        arena = self.arena
        n = len(obs.enemy)
        if self.origin is None:
            r, c = arena.coords(np.asarray(obs.enemy))
            self.origin = np.stack([r, c], axis=1).astype(float)
            self.hits = np.zeros((n, 2, self.memory), dtype=bool)
            self.exact = np.ones((n, len(self.planners)), dtype=bool)
            self.seen = np.zeros(n, dtype=np.int64)
        else:
            for a in np.flatnonzero(obs.enemy_active):
                prev, now = int(obs.enemy_prev[a]), int(obs.enemy[a])
                lp = [nxt is not None and int(nxt[a]) == now for nxt in self.next]
                self.hits[a] = np.roll(self.hits[a], 1, axis=1)
                self.hits[a, :, 0] = (int(arena.next_towards_dz[prev]) == now,
                                      self.line_next(int(a), prev, obs.step - 1) == now)
                self.exact[a] &= np.array(lp, dtype=bool)
                self.seen[a] += 1
        if foretold is not None:
            self.next = list(foretold)
        else:
            self.next = [self._foretell(k, obs) for k in range(len(self.planners))]

    def _foretell(self, k: int, obs: Observation) -> np.ndarray | None:
        """LP attack k's next sectors for the attackers, if it is exact for any active one."""
        if not (self.exact[:, k] & obs.enemy_active).any():
            return None
        view = Observation(obs.step, obs.enemy, obs.enemy_active, obs.own,
                           np.ones(len(obs.own), dtype=bool), obs.own_prev, obs.enemy_prev)
        decision = self.planners[k].step(view)
        return np.asarray(getattr(decision, "destinations", decision), dtype=np.int64)

    def line_next(self, a: int, sector: int, step: int) -> int:
        """Attacker ``a``'s move from ``sector`` at ``step`` if it keeps to its line."""
        assert self.origin is not None  # set by the first update
        point = line_points(self.arena, self.origin[a:a + 1], step + 1.0)[0]
        return step_to_point(self.arena, sector, point, defender=False)

    def line_path(self, a: int, sector: int, step: int) -> np.ndarray:
        """Attacker ``a``'s sectors from ``sector`` into the DZ if it keeps to its line."""
        arena = self.arena
        path = [int(sector)]
        limit = 4 * (arena.width + arena.height)
        while not arena.dz_mask[path[-1]] and len(path) < limit:
            path.append(self.line_next(a, path[-1], step + len(path) - 1))
            if len(path) > 2 and path[-1] == path[-2] == path[-3]:
                break  # held off its line (an obstacle): it gets no closer
        return np.array(path)

    def fits(self, a: int, model: int) -> bool:
        """Whether ``model`` foretold each of attacker ``a``'s last ``memory`` moves."""
        return bool(self.hits[a, model].all())

    def consistent(self, a: int, model: int) -> bool:
        """Whether ``model`` foretold each of attacker ``a``'s last ``memory`` moves, or all
        of them while it has made fewer."""
        seen = min(int(self.seen[a]), self.memory)
        return bool(self.hits[a, model, :seen].all())

    def _exact(self, a: int) -> int | None:
        """The first LP model (still run) that is exact for attacker ``a``, else None."""
        return next((k for k, nxt in enumerate(self.next)
                     if nxt is not None and self.exact[a, k]), None)

    def may_foretell(self, a: int) -> bool:
        """Whether an LP model is still exact for attacker ``a`` (it may have seen fewer than
        ``memory`` of its moves)."""
        return self._exact(a) is not None

    def forecast(self, active: np.ndarray) -> np.ndarray | None:
        """Every attacker's next sector by an LP model exact for it (inactive ones where the
        first such model puts them), or None if some active attacker has no exact model."""
        out = None
        for a in np.flatnonzero(active):
            k = self._exact(int(a))
            if k is None:
                return None
            nxt = self.next[k]
            assert nxt is not None  # _exact picks a model still run
            if out is None:
                out = nxt.copy()
            out[a] = nxt[a]
        return out

    def fork(self) -> AttackerModels:
        """A copy whose records move on apart from these (the planners, which keep nothing
        from one step to the next, are shared)."""
        twin = copy.copy(self)
        for name in ("origin", "hits", "exact", "seen"):
            value = getattr(self, name, None)
            if value is not None:
                setattr(twin, name, value.copy())
        twin.next = list(self.next)
        return twin

    def foretold(self, a: int) -> int | None:
        """Attacker ``a``'s next sector by an LP model that has foretold each of its moves
        (at least ``memory``), else None."""
        k = self._exact(a) if self.seen[a] >= self.memory else None
        nxt = None if k is None else self.next[k]
        return None if nxt is None else int(nxt[a])
