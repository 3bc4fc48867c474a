"""One observation and action encoding for environments and policy strategies alike.

Actions: a unit's action is an index into ``moves(arena)``: 0 stays, 1.. step to a neighbour
in the arena's neighbourhood order (row offset, column offset). An action that would leave the
grid, enter an obstacle or (for a defender) the DZ is illegal: ``action_masks`` says which are
legal, and an illegal action is played as staying.

Observations: per unit, a float32 vector in [0, 1] that carries everything a strategy's
``Observation`` carries, positions as (row / (height - 1), column / (width - 1)):

    [step / max_steps, own row, own column,
     every own unit's row, column, active (this unit's team, in unit order),
     every enemy's row, column, active,
     every enemy's previous row, column, every own unit's previous row, column,
     per action: the distance in moves from its destination to the DZ / the arena's largest,
     per action: the distance from its destination to the nearest active enemy, in moves on the
         open grid (Chebyshev with 8 neighbours, Manhattan with 4), capped at ``NEAR`` / ``NEAR``]

The per-action features are derived from the rest and the arena, which every strategy knows;
they spare a learner the arena's geometry (``action_features`` reads them back).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tournament.game.arena import _OFFSETS, Arena
from tournament.game.team import Team
from tournament.play.strategy import Observation

NEAR = 8
"""Enemy distances in the observation are capped at this many moves."""
GAP_TABLE_LIMIT = 2048
"""Up to this many sectors the capped grid distances are a table (at most 4 M entries)."""
ACTION_FEATURES = ("dz_distance", "enemy_distance")
"""The per-action features at the end of each observation vector, in order."""


def moves(arena: Arena) -> np.ndarray:
    """(actions, 2): the (row, column) offset of each action; action 0 stays."""
    return np.array([(0, 0), *_OFFSETS[arena.neighbourhood]], dtype=np.int64)


def n_actions(arena: Arena) -> int:
    """Actions per unit: staying and one per neighbour."""
    return arena.neighbourhood + 1


def _tables(arena: Arena) -> dict[str, np.ndarray]:
    """Per arena, once: each sector's destination per action, which actions are legal for
    each team, and the sector's normalised (row, column)."""
    def build() -> dict[str, np.ndarray]:
        sectors = np.arange(arena.n_sectors)
        offsets = moves(arena)
        rows = sectors[:, None] // arena.width + offsets[None, :, 0]
        cols = sectors[:, None] % arena.width + offsets[None, :, 1]
        inside = (rows >= 0) & (rows < arena.height) & (cols >= 0) & (cols < arena.width)
        dest = np.where(inside, rows * arena.width + cols, sectors[:, None])
        legal_d = inside & ~(arena.obstacle_mask | arena.dz_mask)[dest]
        legal_a = inside & ~arena.obstacle_mask[dest]
        rc = np.stack([sectors // arena.width / max(arena.height - 1, 1),
                       sectors % arena.width / max(arena.width - 1, 1)], axis=1)
        dz = arena.dist_to_dz
        finite = np.isfinite(dz)
        top = max(float(dz[finite].max()) if finite.any() else 1.0, 1.0)
        dz_feature = np.where(finite, dz / top, 1.0).astype(np.float32)
        out = {"dest": dest, "inside": inside, "defender": legal_d.astype(np.int8),
               "attacker": legal_a.astype(np.int8), "rc": rc.astype(np.float32),
               "dz": dz_feature[dest]}
        if arena.n_sectors <= GAP_TABLE_LIMIT:  # the capped enemy distance, looked up
            gap = arena.grid_gap(sectors[:, None], sectors[None, :])
            out["near"] = (np.minimum(gap, NEAR) / NEAR).astype(np.float32)
        return out

    return arena.cached(("rl_tables",), build)


def targets(arena: Arena, sectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(units, actions): the sector each action leads to, and whether it stays on the grid."""
    tables = _tables(arena)
    sectors = np.asarray(sectors, dtype=np.int64)
    return tables["dest"][sectors], tables["inside"][sectors]


def action_masks(arena: Arena, team: Team, sectors: np.ndarray) -> np.ndarray:
    """(units, actions) int8: 1 where the action is a legal move for a unit at the sector."""
    return _tables(arena)[team.value][np.asarray(sectors, dtype=np.int64)]


def checked_actions(arena: Arena, action: Any, units: int, where: str) -> np.ndarray:
    """``action`` as one move index per unit, 0 to ``n_actions - 1``; anything else is a
    ValueError that names ``where`` and what is wrong."""
    n = n_actions(arena)
    try:
        values = np.asarray(action)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: not an array of actions: {exc}") from None
    if values.shape != (units,):
        raise ValueError(f"{where}: one action per unit ({units}) expected, not an array of "
                         f"shape {values.shape}")
    if values.dtype.kind not in "iuf" or (values.dtype.kind == "f" and not (
            np.isfinite(values).all() and (values == np.round(values)).all())):
        raise ValueError(f"{where}: actions must be whole numbers, not {values.tolist()}")
    values = values.astype(np.int64)
    if ((values < 0) | (values >= n)).any():
        raise ValueError(f"{where}: actions must be from 0 to {n - 1}, not {values.tolist()}")
    return values


def destinations(arena: Arena, team: Team, sectors: np.ndarray,
                 actions: np.ndarray) -> np.ndarray:
    """The sector each unit's action leads to; an illegal action stays."""
    tables = _tables(arena)
    sectors = np.asarray(sectors, dtype=np.int64)
    actions = np.clip(np.asarray(actions, dtype=np.int64), 0, n_actions(arena) - 1)
    legal = tables[team.value][sectors, actions].astype(bool)
    return np.where(legal, tables["dest"][sectors, actions], sectors)


def observation_size(arena: Arena, team: Team) -> int:
    """Length of one unit's observation vector."""
    own = arena.defenders.count if team is Team.DEFENDER else arena.attackers.count
    enemy = arena.attackers.count if team is Team.DEFENDER else arena.defenders.count
    return observation_size_of(own, enemy, n_actions(arena))


def observation_size_of(own: int, enemy: int, actions: int) -> int:
    """Length of one unit's observation vector, from the team sizes and actions per unit."""
    return 3 + 5 * own + 5 * enemy + len(ACTION_FEATURES) * actions


def action_features(observations: np.ndarray, actions: int) -> np.ndarray:
    """(units, features, actions): the per-action features at the end of observation vectors
    (``actions``: actions per unit, the action mask's length), in the order of
    ``ACTION_FEATURES``."""
    tail = np.asarray(observations)[..., -len(ACTION_FEATURES) * actions:]
    return tail.reshape(*tail.shape[:-1], len(ACTION_FEATURES), actions)


def encode(arena: Arena, obs: Observation, max_steps: int) -> np.ndarray:
    """(own units, observation_size): every unit's observation vector."""
    tables = _tables(arena)
    rc = tables["rc"]
    n_own, n_enemy, k = len(obs.own), len(obs.enemy), n_actions(arena)
    out = np.empty((n_own, observation_size_of(n_own, n_enemy, k)), dtype=np.float32)
    row = out[0]
    row[0] = min(obs.step / max(max_steps, 1), 1.0)
    at = 3
    for sectors, active in ((obs.own, obs.own_active), (obs.enemy, obs.enemy_active)):
        block = row[at:at + 3 * len(sectors)].reshape(-1, 3)
        block[:, :2] = rc[sectors]
        block[:, 2] = active
        at += 3 * len(sectors)
    for sectors in (obs.enemy_prev, obs.own_prev):
        row[at:at + 2 * len(sectors)] = rc[sectors].ravel()
        at += 2 * len(sectors)
    out[1:, :at] = row[:at]
    out[:, 1:3] = rc[obs.own]
    out[:, -2 * k:-k] = tables["dz"][obs.own]
    dest = tables["dest"][obs.own]  # (units, actions)
    foes = np.asarray(obs.enemy)[np.asarray(obs.enemy_active, dtype=bool)]
    if not len(foes):
        out[:, -k:] = 1.0
    elif "near" in tables:
        out[:, -k:] = tables["near"][dest[:, :, None], foes].min(axis=2)
    else:
        gap = arena.grid_gap(dest[:, :, None], foes[None, None, :])
        out[:, -k:] = np.minimum(gap.min(axis=2), NEAR) / NEAR
    return out


def unit_masks(arena: Arena, team: Team, own: np.ndarray, active: np.ndarray) -> np.ndarray:
    """The units' action masks; a unit out of play can only stay."""
    masks = action_masks(arena, team, own)
    out = ~np.asarray(active, dtype=bool)
    masks[out] = 0
    masks[out, 0] = 1
    return masks
