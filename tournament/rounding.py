"""Rounding the first LP move to a legal integer move (thesis section 4.3.5 / 4.4.2)."""

from __future__ import annotations

import numpy as np

from tournament.moves import resolve_clashes

INTEGRAL_TOL = 1e-9


def is_integral(values: np.ndarray, tol: float = INTEGRAL_TOL) -> bool:
    """Whether every entry is within ``tol`` of an integer."""
    values = np.asarray(values)
    return bool(np.all(np.abs(values - np.round(values)) <= tol))


def round_first_move(
    positions: np.ndarray,
    arc_src: np.ndarray,
    arc_dst: np.ndarray,
    flows: list[np.ndarray],
    unit_type: np.ndarray,
    score: np.ndarray,
) -> np.ndarray:
    """Each unit's destination from the first-stage flows u*[0] (one vector per type).

    For a unit at s_i (level 1), take the largest flow leaving s_i; move along it if it is at
    least what stays, 1 - (total outflow), else stay (4.3.5 step 2). Ties between outgoing
    flows go to the destination with the larger ``score`` (the stage-1 objective reward),
    then to the lower sector id.

    Two units never end in one sector: when they round into the same one, the unit with the
    larger flow into it keeps it and the other takes its next option in order of flow
    (staying ranked by what stays) that is still free; a final pass bumps any mover into a
    sector where a unit stays (``resolve_clashes``).
    """
    positions = np.asarray(positions, dtype=np.int64)
    options: list[list[tuple[float, int]]] = []
    for i, here in enumerate(positions):
        u = flows[unit_type[i]]
        out = np.flatnonzero(arc_src == here)
        amount = u[out]
        dests = arc_dst[out]
        stay = 1.0 - float(amount.sum())
        order = np.lexsort((dests, -score[dests], -amount))
        ranked = [(float(amount[k]), int(dests[k])) for k in order]
        if ranked and ranked[0][0] >= stay:
            ranked.insert(1, (stay, int(here)))
        else:
            ranked.insert(0, (stay, int(here)))
        options.append(ranked)
    claimed: dict[int, int] = {}
    choice = positions.copy()
    for i in sorted(range(len(positions)), key=lambda i: (-options[i][0][0], i)):
        for _, dest in options[i]:
            if dest not in claimed:
                claimed[dest] = i
                choice[i] = dest
                break
        else:
            choice[i] = positions[i]
    return resolve_clashes(positions, choice)
