"""Attackers that do not plan: scripted paths, straight-line drones and random walks."""

from __future__ import annotations

from typing import Literal

import numpy as np

from tournament import Arena, Observation, Strategy, Team
from tournament.game.moves import resolve_clashes, step_to_point
from tournament.planning.feedback import defense_kernel


def line_points(arena: Arena, origin: np.ndarray, travel: float) -> np.ndarray:
    """(units, 2): the grid points ``travel`` sectors from each ``origin`` (row, col) along the
    straight line to the DZ centre, held at the centre once there (the drill's lines)."""
    delta = np.array(arena.coords(arena.dz_centre), dtype=float) - origin
    length = np.hypot(delta[:, 0], delta[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = np.where(length[:, None] > 0, delta / length[:, None], 0.0)
    return origin + unit * np.minimum(travel, length)[:, None]


class ScriptedPath(Strategy):
    """Attackers follow pre-specified paths unknown to the defenders (thesis section 5.4).

    The paths come from the arena file (``attackers.paths``) or are drawn from the match seed
    at the start: from its start sector each attacker steps to a neighbour closer to the DZ,
    or, with probability ``wander``, to one at the same distance (a sideways step), until it is
    in the DZ. An attacker whose next sector is taken by a teammate waits one step.

    Parameters:
        source: "arena" (the arena's paths), "generated" (drawn from the seed) or "auto"
            (the arena's paths where it has them, else generated).
        wander: probability of a sideways step when a path is generated.
    """

    name = "scripted"
    teams = (Team.ATTACKER,)

    def __init__(self, source: Literal["auto", "arena", "generated"] = "auto",
                 wander: float = 0.3) -> None:
        if not 0.0 <= wander <= 1.0:
            raise ValueError(f"wander must be in [0, 1], not {wander}")
        self.source = source
        self.wander = wander

    def start(self, arena: Arena, team: Team, rng: np.random.Generator) -> None:
        """Fix every attacker's path for the match."""
        super().start(arena, team, rng)
        given = arena.attackers.paths
        if self.source == "arena" and given is None:
            raise ValueError(f"arena {arena.name!r} has no attackers.paths (source=arena)")
        self.paths: list[list[int]] | None = (
            [list(p) for p in given] if given is not None and self.source != "generated" else None
        )
        self.index: np.ndarray | None = None

    def generate(self, start: int) -> list[int]:
        """A random path from ``start`` into the DZ (at most ``max_steps`` long)."""
        arena = self.arena
        path = [int(start)]
        dist = arena.dist_to_dz
        while not arena.dz_mask[path[-1]] and len(path) <= arena.max_steps:
            here = path[-1]
            nbrs = arena.neighbours_of(here)
            closer = nbrs[dist[nbrs] < dist[here]]
            level = nbrs[dist[nbrs] == dist[here]]
            if len(level) and self.rng.random() < self.wander:
                path.append(int(self.rng.choice(level)))
            elif len(closer):
                path.append(int(self.rng.choice(closer)))
            else:
                break
        return path

    def _ready(self, obs: Observation) -> tuple[list[list[int]], np.ndarray]:
        if self.paths is None:
            self.paths = [self.generate(s) for s in obs.own]
        if self.index is None:
            self.index = np.zeros(len(obs.own), dtype=np.int64)
        return self.paths, self.index

    def script(self, obs: Observation, horizon: int) -> np.ndarray:
        """The next ``horizon`` sectors of every path (the last sector held at the end)."""
        paths, index = self._ready(obs)
        ahead = np.arange(1, horizon + 1)
        return np.array([[p[min(i + h, len(p) - 1)] for p, i in zip(paths, index, strict=True)]
                         for h in ahead], dtype=np.int64).reshape(horizon, len(paths))

    def step(self, obs: Observation) -> np.ndarray:
        """The next sector of each attacker's path."""
        paths, index = self._ready(obs)
        desired = np.array([p[min(i + 1, len(p) - 1)] for p, i in zip(paths, index, strict=True)])
        orders = resolve_clashes(obs.own, desired, obs.own_active)
        moved = (orders == desired) & (orders != obs.own)
        self.index = self.index + moved
        return orders


class Drone(Strategy):
    """RoboFlag-drill drones: straight lines at constant speed towards the DZ centre (section 4.2).

    Each attacker tracks the point that moves from its start towards the DZ centre at
    ``speed`` sectors per step, stepping each time to the legal sector nearest that point.

    Parameters:
        speed: sectors per step along the straight line (at most 1.5, a diagonal move).
    """

    name = "drone"
    teams = (Team.ATTACKER,)

    def __init__(self, speed: float = 1.0) -> None:
        if not 0.0 < speed <= 1.5:
            raise ValueError(f"speed must be in (0, 1.5], not {speed}")
        self.speed = speed

    def start(self, arena: Arena, team: Team, rng: np.random.Generator) -> None:
        """Forget the previous match's lines."""
        super().start(arena, team, rng)
        self.origin: np.ndarray | None = None

    def _advance(self, own: np.ndarray, active: np.ndarray, step: int) -> np.ndarray:
        """Where each active drone heads at ``step``, teammates ignored."""
        arena = self.arena
        if self.origin is None:
            r, c = arena.coords(own)
            self.origin = np.stack([r, c], axis=1).astype(float)
        point = line_points(arena, self.origin, self.speed * (step + 1))
        desired = np.array(own, dtype=np.int64)
        for i in np.flatnonzero(active):
            if arena.dz_mask[desired[i]]:
                continue
            desired[i] = step_to_point(arena, desired[i], point[i], defender=False)
        return desired

    def script(self, obs: Observation, horizon: int) -> np.ndarray:
        """Each drone's next ``horizon`` sectors along its line (teammates ignored)."""
        out = np.empty((horizon, len(obs.own)), dtype=np.int64)
        here = np.array(obs.own, dtype=np.int64)
        for h in range(horizon):
            here = self._advance(here, obs.own_active, obs.step + h)
            out[h] = here
        return out

    def step(self, obs: Observation) -> np.ndarray:
        """Move each drone towards its point on the line."""
        desired = self._advance(obs.own, obs.own_active, obs.step)
        return resolve_clashes(obs.own, desired, obs.own_active)


class RandomWalk(Strategy):
    """Random walk towards the DZ drawn from the defense feedback law (4.34), or (4.41).

    Each step every attacker samples its next sector from the transition probabilities
    the defenders' own G-matrix assumes, so this is the attacker that G models exactly.

    Parameters:
        n_dsn: 0 for every neighbour (4.34), else the n_dsn most promising ones (4.41).
    """

    name = "random-walk"
    teams = (Team.ATTACKER,)

    def __init__(self, n_dsn: int = 0) -> None:
        if n_dsn < 0:
            raise ValueError(f"n_dsn must be 0 (all neighbours) or positive, not {n_dsn}")
        self.n_dsn = n_dsn

    def step(self, obs: Observation) -> np.ndarray:
        """Sample each active attacker's next sector."""
        kernel = defense_kernel(self.arena, self.n_dsn or None)
        desired = obs.own.copy()
        for i in np.flatnonzero(obs.own_active):
            s = obs.own[i]
            lo, hi = kernel.indptr[s], kernel.indptr[s + 1]
            probs = kernel.data[lo:hi]
            desired[i] = kernel.indices[lo:hi][self.rng.choice(hi - lo, p=probs / probs.sum())]
        return resolve_clashes(obs.own, desired, obs.own_active)
