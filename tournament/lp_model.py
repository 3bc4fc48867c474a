"""The planning LP of sections 3.4 and 4.3-4.4, built from sparse arrays (SPEC section 2).

Per resource type (one for the aggregate model (4.16)/(4.27), one per unit for (4.10)) and
stage t = 0..N-1 the variables are the flows u[t] over the team's real arcs and the levels
x[t + 1] of every sector. The rows, stage by stage, instead of the dense T matrices:

- dynamics (2.15): x[t + 1] - x[t] - (B_in - B_out) u[t] = 0, with x[0] on the right;
- continuity (2.27)/(3.34): B_out u[t] - x[t] <= 0 (<= x[0] at t = 0);
- bounds: 0 <= x <= 1 (4.2), u >= 0; the DZ is closed to defenders by their arcs (4.6).

The full constraint matrix depends only on the arena, team, horizon and number of types: it
is built once and cached. Each step keeps only the sector-stages the team can reach in time
(distance from its units at most t) and the arcs leaving them, an exact reduction: the
dropped variables are zero in every feasible point.

The "bounds" reduction goes further: sector-stages that no optimal solution uses are dropped.
One path per unit (the flow decomposes so) bounds what any solution through a sector-stage
can be worth (``bound_mask``), against the value of a feasible solution found greedily; the
reduced LP keeps every optimal solution, so its optimum is the full LP's. Where a kept
sector's next stage was dropped, staying is impossible and its continuity row becomes an
equality (everything there must move on).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from tournament.arena import Arena
from tournament.feedback import moves
from tournament.strategy import Team


@dataclass(frozen=True, eq=False)
class TeamGraph:
    """The arcs a team may use (real neighbour pairs; staying is not an arc)."""

    arena: Arena
    team: Team

    @cached_property
    def arcs(self) -> tuple[np.ndarray, np.ndarray]:
        """(src, dst) of the team's arcs, sorted by src, dst."""
        src, dst = moves(self.arena, self.team)
        real = src != dst
        return src[real], dst[real]

    @property
    def n_arcs(self) -> int:
        """Number of arcs."""
        return len(self.arcs[0])

    def reach(self, starts: np.ndarray, horizon: int) -> np.ndarray:
        """(horizon + 1, sectors): sectors within t moves of any start, t = 0..horizon."""
        dist = self.arena.distances_from(np.asarray(starts), defenders=self.team is Team.DEFENDER)
        nearest = dist.min(axis=0) if len(starts) else np.full(self.arena.n_sectors, np.inf)
        return nearest[None, :] <= np.arange(horizon + 1)[:, None]


def team_graph(arena: Arena, team: Team) -> TeamGraph:
    """The team's arc structure, cached per arena."""
    return arena.cached(("team_graph", team), lambda: TeamGraph(arena, team))


@dataclass(frozen=True, eq=False)
class FullModel:
    """The unreduced LP of one type over the horizon, as COO arrays in CSR order.

    Column layout: x[1..N] (N * n_s), then u[0..N-1] (N * n_a). Row layout: dynamics rows
    (t + 1, s) for t = 0..N-1, then continuity rows (t, s) for t = 0..N-1.
    """

    graph: TeamGraph
    horizon: int

    @property
    def n_sectors(self) -> int:
        """Sectors per stage."""
        return self.graph.arena.n_sectors

    @property
    def n_cols(self) -> int:
        """Variables of one type."""
        return self.horizon * (self.n_sectors + self.graph.n_arcs)

    @property
    def n_rows(self) -> int:
        """Rows of one type."""
        return 2 * self.horizon * self.n_sectors

    def x_col(self, t: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Column of x[t, s], t = 1..N."""
        return (t - 1) * self.n_sectors + s

    def u_col(self, t: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Column of u[t, a], t = 0..N-1."""
        return self.horizon * self.n_sectors + t * self.graph.n_arcs + a

    @cached_property
    def coo(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row, col, value) of every non-zero, sorted by row then column."""
        n, horizon = self.n_sectors, self.horizon
        src, dst = self.graph.arcs
        arcs = np.arange(len(src))
        rows, cols, vals = [], [], []
        for t in range(horizon):
            dyn = t * n  # dynamics row of (t + 1, s)
            rows += [dyn + np.arange(n), dyn + dst, dyn + src]
            cols += [self.x_col(np.full(n, t + 1), np.arange(n)),
                     self.u_col(t, arcs), self.u_col(t, arcs)]
            vals += [np.ones(n), -np.ones(len(src)), np.ones(len(src))]
            if t > 0:
                rows.append(dyn + np.arange(n))
                cols.append(self.x_col(np.full(n, t), np.arange(n)))
                vals.append(-np.ones(n))
            cont = horizon * n + t * n  # continuity row of (t, s)
            rows.append(cont + src)
            cols.append(self.u_col(t, arcs))
            vals.append(np.ones(len(src)))
            if t > 0:
                rows.append(cont + np.arange(n))
                cols.append(self.x_col(np.full(n, t), np.arange(n)))
                vals.append(-np.ones(n))
        row = np.concatenate(rows)
        col = np.concatenate(cols)
        val = np.concatenate(vals)
        order = np.lexsort((col, row))
        return row[order], col[order], val[order]


def full_model(arena: Arena, team: Team, horizon: int) -> FullModel:
    """The unreduced model of one type, built once per arena, team and horizon."""
    return arena.cached(("lp_full_model", team, horizon),
                        lambda: FullModel(team_graph(arena, team), horizon))


@dataclass
class ReducedLP:
    """One step's LP, all types stacked (block diagonal), ready for a backend."""

    matrix: sp.csr_matrix
    row_lb: np.ndarray
    row_ub: np.ndarray
    var_lb: np.ndarray
    var_ub: np.ndarray
    objective: np.ndarray
    x_index: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    """Per type: (column, stage t, sector) of each kept x variable."""
    u0_index: list[tuple[np.ndarray, np.ndarray]]
    """Per type: (column, arc) of each kept u[0] variable."""
    is_equality: np.ndarray
    horizon: int
    """Per type: (column, head sector) of each arc that leaves the pruned model."""
    offset: float = 0.0
    """Constant added to the objective (the l1 objective's terms for dropped sectors)."""

    @property
    def n_vars(self) -> int:
        """Variables."""
        return self.matrix.shape[1]

    @property
    def n_rows(self) -> int:
        """Constraints."""
        return self.matrix.shape[0]


def _move_tables(graph: TeamGraph) -> tuple[np.ndarray, np.ndarray]:
    """(out, into), each (neighbourhood + 1, sectors): column s lists the sectors one move
    away from / towards s, staying included, padded with s itself (for max-plus sweeps; a
    repeated entry does not change a maximum). Reductions run over axis 0, which numpy
    vectorises, unlike a short last axis."""
    def build() -> tuple[np.ndarray, np.ndarray]:
        src, dst = moves(graph.arena, graph.team)
        n = graph.arena.n_sectors
        width = graph.arena.neighbourhood + 1
        tables = []
        for key, value in ((src, dst), (dst, src)):
            order = np.lexsort((value, key))
            key, value = key[order], value[order]
            slot = np.arange(len(key)) - np.searchsorted(key, key)
            table = np.repeat(np.arange(n)[:, None], width, axis=1)
            table[key, slot] = value
            tables.append(np.ascontiguousarray(table.T))
        return tables[0], tables[1]

    return graph.arena.cached(("move_tables", graph.team), build)


def best_to_go(graph: TeamGraph, reward: np.ndarray, blocked: np.ndarray | None = None):
    """B[t, s]: the most reward one unit at (t, s) can still collect, t = 0..N (-inf: none).

    Row t >= 1 includes the reward of (t, s) itself; ``blocked`` sector-stages are closed.
    """
    horizon, n = reward.shape
    out_table, _ = _move_tables(graph)
    out = np.empty((horizon + 1, n))
    out[horizon] = reward[horizon - 1]
    if blocked is not None:
        out[horizon][blocked[horizon]] = -np.inf
    for t in range(horizon - 1, -1, -1):
        out[t] = out[t + 1][out_table].max(axis=0)
        if t >= 1:
            out[t] += reward[t - 1]
        if blocked is not None:
            out[t][blocked[t]] = -np.inf
    return out


def best_so_far(graph: TeamGraph, starts: np.ndarray, reward: np.ndarray) -> np.ndarray:
    """F[i, t, s]: the most reward unit i, from ``starts[i]``, can have collected on reaching
    (t, s) (-inf: it cannot be there)."""
    horizon, n = reward.shape
    _, in_table = _move_tables(graph)
    k = len(starts)
    out = np.full((k, horizon + 1, n), -np.inf)
    out[np.arange(k), 0, starts] = 0.0
    for row in out:
        for t in range(1, horizon + 1):
            row[t] = row[t - 1][in_table].max(axis=0)
            row[t] += reward[t - 1]
    return out


def _best_paths(graph: TeamGraph, togo: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """(units, N + 1): the sectors, stage by stage, of each unit's best path under ``togo``."""
    out_table, _ = _move_tables(graph)
    horizon = togo.shape[0] - 1
    here = np.asarray(starts, dtype=np.int64)
    paths = np.empty((len(here), horizon + 1), dtype=np.int64)
    paths[:, 0] = here
    rows = np.arange(len(here))
    for t in range(1, horizon + 1):
        options = out_table[:, here]
        here = options[np.argmax(togo[t][options], axis=0), rows]
        paths[:, t] = here
    return paths


def _greedy_value(graph: TeamGraph, starts: np.ndarray, reward: np.ndarray,
                  togo: np.ndarray) -> float:
    """A feasible objective value (a lower bound on the optimum, in reward terms).

    If the units' individually best paths share no sector-stage they are jointly optimal;
    otherwise units take, one after the other, their best path among the sector-stages
    still free (-inf if one is left with none).
    """
    horizon, n = reward.shape
    paths = _best_paths(graph, togo, starts)
    same = paths[:, None, :] == paths[None, :, :]
    if same.sum() == len(starts) * (horizon + 1):  # only each path with itself
        return float(togo[0][starts].sum())
    blocked = np.zeros((horizon + 1, n), dtype=bool)
    blocked[0, starts] = True
    total = 0.0
    stages = np.arange(horizon + 1)
    for i in np.argsort(-togo[0][starts], kind="stable"):
        blocked[0, starts[i]] = False
        free = best_to_go(graph, reward, blocked)
        if not np.isfinite(free[0, starts[i]]):
            return -np.inf
        total += float(free[0, starts[i]])
        blocked[stages, _best_paths(graph, free, starts[i : i + 1])[0]] = True
    return total


def bound_mask(graph: TeamGraph, starts: np.ndarray, reward: np.ndarray) -> np.ndarray:
    """(N + 1, sectors): the sector-stages some optimal solution may use.

    With one path per unit (the flow decomposes so), a solution through (t, s) by unit i is
    worth at most P_i(t, s) + sum of the other units' best values, P_i being unit i's best
    path through (t, s). If that is below the value L of a feasible solution (found
    greedily), no optimal solution uses (t, s): dropping it leaves the optimum unchanged.
    """
    starts = np.asarray(starts, dtype=np.int64)
    togo = best_to_go(graph, reward)
    best = togo[0][starts]
    total = float(best.sum())
    lower = _greedy_value(graph, starts, reward, togo) if len(starts) > 1 else total
    if not np.isfinite(lower):
        return np.ones_like(togo, dtype=bool)
    own = np.vstack([np.zeros((1, reward.shape[1])), reward])  # counted in both sweeps
    through = best_so_far(graph, starts, reward) + (togo - own)[None]
    slack = (total - best)[:, None, None]
    tol = 1e-9 * (1.0 + abs(lower))
    return (through + slack >= lower - tol).any(axis=0)


def node_masks(graph: TeamGraph, starts: np.ndarray, reward: np.ndarray,
               reduction: str) -> np.ndarray:
    """(N + 1, sectors): the sector-stages kept for one type whose units start at ``starts``.

    ``reduction``: "none" keeps every free sector-stage; "reach" those the type can reach in
    time; "bounds" those, of the reachable ones, that some optimal solution may use.
    """
    horizon, n = reward.shape
    if reduction == "none":
        kept = np.ones((horizon + 1, n), dtype=bool)
        kept[:, graph.arena.obstacle_mask] = False
        kept[0] = graph.reach(starts, 0)[0]
        return kept
    reach = graph.reach(starts, horizon)
    if reduction == "reach":
        return reach
    kept = reach & bound_mask(graph, starts, reward)
    kept[0] = reach[0]  # the starts themselves are always kept
    return kept


def reduce_type(
    model: FullModel, starts: np.ndarray, reward: np.ndarray, reduction: str = "reach"
) -> dict[str, np.ndarray]:
    """The kept rows and columns of one type, and which continuity rows are equalities."""
    n, horizon = model.n_sectors, model.horizon
    src, dst = model.graph.arcs
    node = node_masks(model.graph, starts, reward, reduction)
    arcs = node[:-1][:, src] & node[1:][:, dst]
    keep_col = np.zeros(model.n_cols, dtype=bool)
    keep_col[: horizon * n] = node[1:].ravel()
    keep_col[horizon * n :] = arcs.ravel()
    keep_row = np.zeros(model.n_rows, dtype=bool)
    keep_row[: horizon * n] = node[1:].ravel()
    keep_row[horizon * n :] = node[:-1].ravel()
    no_stay = np.zeros(model.n_rows, dtype=bool)
    no_stay[horizon * n :] = (node[:-1] & ~node[1:]).ravel()
    return {"rows": keep_row, "cols": keep_col, "no_stay": no_stay}


def build_lp(
    arena: Arena,
    team: Team,
    horizon: int,
    starts_per_type: list[np.ndarray],
    rewards_per_type: list[np.ndarray],
    *,
    reduction: str = "reach",
) -> ReducedLP:
    """The reduced LP: minimise -sum_t reward[t] . x[t] for every type, stacked.

    ``starts_per_type[j]``: sectors of the units of type j (one for the per-unit model, all
    of them for the aggregate one). ``rewards_per_type[j]``: (horizon, sectors), the
    coefficient of x[t + 1] in the inner-product objective (4.16)/(4.22)/(4.27).
    ``reduction`` is "none", "reach" or "bounds" (see ``reduce_type``).
    """
    model = full_model(arena, team, horizon)
    row, col, val = model.coo
    n = model.n_sectors
    blocks, lbs, ubs, objs, vlbs, vubs, eqs = [], [], [], [], [], [], []
    x_index, u0_index = [], []
    col_base = 0
    for starts, reward in zip(starts_per_type, rewards_per_type, strict=True):
        keep = reduce_type(model, starts, np.asarray(reward, dtype=np.float64), reduction)
        keep_row, keep_col = keep["rows"], keep["cols"]
        nz = keep_row[row] & keep_col[col]
        row_map = np.cumsum(keep_row) - 1
        col_map = np.cumsum(keep_col) - 1
        n_rows, n_cols = int(keep_row.sum()), int(keep_col.sum())
        new_rows = row_map[row[nz]]
        indptr = np.zeros(n_rows + 1, dtype=np.int64)
        np.cumsum(np.bincount(new_rows, minlength=n_rows), out=indptr[1:])
        blocks.append(sp.csr_matrix((val[nz], col_map[col[nz]], indptr),
                                    shape=(n_rows, n_cols)))
        x0 = np.zeros(n)
        np.add.at(x0, np.asarray(starts, dtype=np.int64), 1.0)
        kept_rows = np.flatnonzero(keep_row)
        rhs = np.zeros(model.n_rows)
        rhs[:n] = x0  # dynamics at t = 0: x[1] - B u[0] = x[0]
        rhs[horizon * n : horizon * n + n] = x0  # continuity at t = 0: B_out u[0] <= x[0]
        equality = (kept_rows < horizon * n) | keep["no_stay"][kept_rows]
        lbs.append(np.where(equality, rhs[kept_rows], -np.inf))
        ubs.append(rhs[kept_rows])
        eqs.append(equality)
        kept_cols = np.flatnonzero(keep_col)
        is_x = kept_cols < horizon * n
        obj = np.zeros(n_cols)
        t_x, s_x = np.divmod(kept_cols[is_x], n)
        obj[is_x] = -np.asarray(reward)[t_x, s_x]
        objs.append(obj)
        vlbs.append(np.zeros(n_cols))
        vubs.append(np.where(is_x, 1.0, np.inf))
        x_index.append((col_base + np.flatnonzero(is_x), t_x + 1, s_x))
        u_local = kept_cols[~is_x] - horizon * n
        t_u, arc = np.divmod(u_local, model.graph.n_arcs)
        first = t_u == 0
        u0_index.append((col_base + np.flatnonzero(~is_x)[first], arc[first]))
        col_base += n_cols
    return ReducedLP(
        matrix=sp.block_diag(blocks, format="csr") if len(blocks) > 1 else blocks[0],
        row_lb=np.concatenate(lbs),
        row_ub=np.concatenate(ubs),
        var_lb=np.concatenate(vlbs),
        var_ub=np.concatenate(vubs),
        objective=np.concatenate(objs),
        x_index=x_index,
        u0_index=u0_index,
        is_equality=np.concatenate(eqs),
        horizon=horizon,
    )


def add_l1_objective(lp: ReducedLP, targets_per_type: list[np.ndarray]) -> ReducedLP:
    """Replace the objective by sum |x - e| (3.47): a slack Y >= |x - e| per kept x.

    x of dropped sector-stages is 0, so their |0 - e| = e enters as a constant offset.
    """
    offset = 0.0
    all_x = np.concatenate([idx[0] for idx in lp.x_index])
    target = np.concatenate([np.asarray(e)[t - 1, s]
                             for (_, t, s), e in zip(lp.x_index, targets_per_type, strict=True)])
    for (_, t, s), e in zip(lp.x_index, targets_per_type, strict=True):
        e = np.asarray(e)
        kept = np.zeros(e.shape, dtype=bool)
        kept[t - 1, s] = True
        offset += float(e[~kept].sum())
    k = len(all_x)
    n_vars = lp.n_vars
    y_cols = n_vars + np.arange(k)
    ones = np.ones(k)
    # x - Y <= e  and  -x - Y <= -e
    upper = sp.csr_matrix((np.concatenate([ones, -ones]),
                           (np.concatenate([np.arange(k)] * 2), np.concatenate([all_x, y_cols]))),
                          shape=(k, n_vars + k))
    lower = sp.csr_matrix((np.concatenate([-ones, -ones]),
                           (np.concatenate([np.arange(k)] * 2), np.concatenate([all_x, y_cols]))),
                          shape=(k, n_vars + k))
    rows_lb = np.full(2 * k, -np.inf)
    rows_ub = np.concatenate([target, -target])
    matrix = sp.vstack([sp.hstack([lp.matrix, sp.csr_matrix((lp.n_rows, k))]), upper, lower],
                       format="csr")
    objective = np.concatenate([np.zeros(n_vars), ones])
    return ReducedLP(
        matrix=matrix,
        row_lb=np.concatenate([lp.row_lb, rows_lb]),
        row_ub=np.concatenate([lp.row_ub, rows_ub]),
        var_lb=np.concatenate([lp.var_lb, np.zeros(k)]),
        var_ub=np.concatenate([lp.var_ub, np.full(k, np.inf)]),
        objective=objective,
        x_index=lp.x_index,
        u0_index=lp.u0_index,
        is_equality=np.concatenate([lp.is_equality, np.zeros(2 * k, dtype=bool)]),
        horizon=lp.horizon,
        offset=offset,
    )
