"""Rounding the first LP move to a legal integer move (thesis section 4.3.5 / 4.4.2)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tournament.game.moves import resolve_clashes

INTEGRAL_TOL = 1e-9


def is_integral(values: np.ndarray, tol: float = INTEGRAL_TOL) -> bool:
    """Whether every entry is within ``tol`` of an integer."""
    values = np.asarray(values)
    return bool(np.all(np.abs(values - np.round(values)) <= tol))


def _flow_at(flow: np.ndarray | tuple[np.ndarray, np.ndarray], arcs: np.ndarray) -> np.ndarray:
    if not isinstance(flow, tuple):
        return np.asarray(flow)[arcs]
    keys, values = flow
    at = np.minimum(np.searchsorted(keys, arcs), max(len(keys) - 1, 0))
    found = (keys[at] == arcs) if len(keys) else np.zeros(len(arcs), dtype=bool)
    return np.where(found, values[at] if len(keys) else 0.0, 0.0)


def _planned_moves(positions: np.ndarray, arc_src: np.ndarray, arc_dst: np.ndarray,
                   flow: tuple[np.ndarray, np.ndarray]) -> np.ndarray | None:
    """Each unit's planned move if the (arc, flow) pairs are integral, the units stand on
    distinct sectors and no two moves clash: what the general rule grants then. Else None."""
    keys, values = flow
    whole = np.abs(values - 1.0) <= INTEGRAL_TOL
    if not (whole | (np.abs(values) <= INTEGRAL_TOL)).all():
        return None
    k = len(positions)
    if len(set(positions.tolist())) < k:
        return None
    keys = keys[whole]
    order = np.argsort(positions)
    ranked = positions[order]
    src = arc_src[keys]
    at = np.minimum(np.searchsorted(ranked, src), k - 1)
    mine = ranked[at] == src  # flows out of other sectors are not the units' options
    unit = order[at[mine]]
    if len(set(unit.tolist())) < len(unit):
        return None
    choice = positions.copy()
    choice[unit] = arc_dst[keys[mine]]
    return choice if len(set(choice.tolist())) == k else None


def round_first_move(
    positions: np.ndarray,
    arc_src: np.ndarray,
    arc_dst: np.ndarray,
    flows: Sequence[np.ndarray | tuple[np.ndarray, np.ndarray]],
    unit_type: np.ndarray,
    score: np.ndarray,
) -> np.ndarray:
    """Each unit's destination from the first-stage flows u*[0], one per type: a vector over
    the arcs, or (arc, flow) pairs sorted by arc for the non-zero ones.

    A unit at s_i (level 1) has one option per arc leaving s_i, worth the flow on it, and
    staying, worth what stays, 1 - (total outflow) (4.3.5 step 2). Its options rank by worth;
    at equal worth a move before staying, then the destination with the larger ``score``
    (the stage-1 objective reward), then the lower sector id. With integral flows each unit
    has one option of worth 1, its planned move.

    Options are granted in order of worth over all units (equal worth: the lower unit
    first, then its own ranking), each to a unit not yet placed and a sector not yet taken,
    so where two units round into one sector the one with the larger flow into it keeps it
    and the other takes its next option. A unit left without one stays, and a final pass
    bumps any mover into a sector where a unit stays (``resolve_clashes``). ``arc_src`` must
    be sorted.
    """
    positions = np.asarray(positions, dtype=np.int64)
    k = len(positions)
    if k and len(flows) == 1 and isinstance(flows[0], tuple):
        planned = _planned_moves(positions, arc_src, arc_dst, flows[0])
        if planned is not None:
            return planned
    lo = np.searchsorted(arc_src, positions, side="left")
    hi = np.searchsorted(arc_src, positions, side="right")
    counts = hi - lo
    unit = np.repeat(np.arange(k), counts)
    arcs = np.repeat(lo - np.cumsum(counts) + counts, counts) + np.arange(int(counts.sum()))
    if len(flows) == 1:
        amount = _flow_at(flows[0], arcs)
    else:
        types = np.asarray(unit_type)[unit]
        amount = np.zeros(len(arcs))
        for j in np.unique(types):
            mine = types == j
            amount[mine] = _flow_at(flows[j], arcs[mine])
    stay = 1.0 - np.bincount(unit, weights=amount, minlength=k)
    whole = amount > 1.0 - INTEGRAL_TOL
    if (whole | (np.abs(amount) <= INTEGRAL_TOL)).all() and (np.abs(stay) <= INTEGRAL_TOL)[
            unit[whole]].all():
        # Integral flows: each unit's one option of worth 1 is its planned move; where
        # those are all different sectors, every unit is granted its own and none clash.
        choice = positions.copy()
        choice[unit[whole]] = arc_dst[arcs[whole]]
        if len(set(choice.tolist())) == k:
            return choice
    unit = np.concatenate([unit, np.arange(k)])
    dest = np.concatenate([arc_dst[arcs], positions])
    amount = np.concatenate([amount, stay])
    is_stay = np.concatenate([np.zeros(len(arcs), bool), np.ones(k, bool)])
    order = np.lexsort((dest, -score[dest], is_stay, unit, -amount))
    placed = np.zeros(k, dtype=bool)
    taken: set[int] = set()
    choice = positions.copy()
    for i, d in zip(unit[order].tolist(), dest[order].tolist(), strict=True):
        if not placed[i] and d not in taken:
            placed[i] = True
            taken.add(d)
            choice[i] = d
    return resolve_clashes(positions, choice)
