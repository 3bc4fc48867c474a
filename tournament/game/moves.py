"""Helpers for strategy writers: legal next steps towards targets, and clash-free orders."""

from __future__ import annotations

import numpy as np

from tournament.game.arena import Arena


def candidates(arena: Arena, sector: int, *, defender: bool) -> np.ndarray:
    """The sectors one move from ``sector`` (itself first), closed sectors left out."""
    nbrs = arena.neighbours_of(int(sector))
    if defender:
        nbrs = nbrs[arena.defender_mask[nbrs]]
    return np.concatenate([[int(sector)], nbrs])


def step_to_point(arena: Arena, sector: int, point: np.ndarray, *, defender: bool) -> int:
    """The legal move from ``sector`` nearest the grid point ``point`` (row, col) in Euclidean
    distance; ties go to the sector nearer the DZ, then to the candidate order."""
    cand = candidates(arena, sector, defender=defender)
    gap = np.hypot(arena.rows[cand] - point[0], arena.cols[cand] - point[1])
    return int(cand[np.lexsort((arena.dist_to_dz[cand], gap))[0]])


def step_towards(
    arena: Arena, positions: np.ndarray, targets: np.ndarray, *, defender: bool
) -> np.ndarray:
    """For each unit, the legal move that most shortens its distance (in moves) to its target.

    Ties go to the candidate nearest the target in Euclidean distance, then to staying.
    A unit whose target is unreachable, or that stands on it, stays.
    """
    positions = np.asarray(positions, dtype=np.int64)
    targets = np.asarray(targets, dtype=np.int64)
    out = positions.copy()
    if len(positions) == 0:
        return out
    dist = arena.distances_from(targets, defenders=defender)
    tr, tc = arena.coords(targets)
    for i, (pos, target) in enumerate(zip(positions, targets, strict=True)):
        if pos == target or not np.isfinite(dist[i, pos]):
            continue
        cand = candidates(arena, pos, defender=defender)
        d = dist[i, cand]
        euclid = np.hypot(arena.rows[cand] - tr[i], arena.cols[cand] - tc[i])
        best = np.lexsort((euclid, d))[0]
        out[i] = cand[best]
    return out


def resolve_clashes(
    current: np.ndarray, desired: np.ndarray, movable: np.ndarray | None = None
) -> np.ndarray:
    """Orders in which no two units end in one sector.

    Where several units want one sector, a unit already standing there keeps it, else the
    lowest-numbered unit gets it; the others stay where they are, which can in turn bump units
    that wanted to move into their sectors. Units not ``movable`` (inactive) stay and block
    nothing. Units that already share a sector (sensed positions can) may stay there.
    """
    current = np.asarray(current, dtype=np.int64)
    out = np.asarray(desired, dtype=np.int64).copy()
    movable = np.ones(len(current), dtype=bool) if movable is None else np.asarray(movable)
    out[~movable] = current[~movable]
    idx = np.flatnonzero(movable)
    while True:
        claims: dict[int, int] = {}
        bumped = False
        # Units that stay are placed first so that they win their own sector.
        order = sorted(idx, key=lambda i: (out[i] != current[i], i))
        for i in order:
            s = int(out[i])
            if s not in claims:
                claims[s] = int(i)
            elif out[i] != current[i]:
                out[i] = current[i]
                bumped = True
            # else: two units already share the sector (sensed positions, as on the Cornell
            # engine, can); staying is all either can do.
        if not bumped:
            return out
