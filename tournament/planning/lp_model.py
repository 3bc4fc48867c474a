"""The planning LP of sections 3.4 and 4.3-4.4, built from arrays (docs/thesis.md).

Per resource type (one for the aggregate model (4.16)/(4.27), one per unit for (4.10)) and
stage t = 0..N-1 the variables are the flows u[t] over the team's real arcs and the levels
x[t + 1] of every sector. The rows, stage by stage, instead of the dense T matrices:

- dynamics (2.15): x[t + 1] - x[t] - (B_in - B_out) u[t] = 0, with x[0] on the right;
- continuity (2.27)/(3.34): B_out u[t] - x[t] <= 0 (<= x[0] at t = 0);
- bounds: 0 <= x <= 1 (4.2), u >= 0; the DZ is closed to defenders by their arcs (4.6).

Everything is computed on the type's *region*, the sectors it can reach within the horizon
(a BFS bounded by N from its units), so a step costs what its reduced LP holds, not what
the arena holds; a region of most of a small arena (``WHOLE_SHARE``) is planned on all of
it instead, from tables cached per arena, the sector-stages reached too late never kept.
Each step keeps only the sector-stages the type can reach in time and the
arcs between them, an exact reduction: the dropped variables are zero in every feasible point.

The "bounds" reduction goes further: sector-stages that no optimal solution uses are dropped.
One path per unit (the flow decomposes so) bounds what any solution through a sector-stage
can be worth (``bound_mask``), against the value of a feasible solution found greedily; the
reduced LP keeps every optimal solution, so its optimum is the full LP's. Where a kept
sector's next stage was dropped, staying is impossible and its continuity row becomes an
equality (everything there must move on). When the greedy solution's value meets the bound
it is optimal, and with the tie rule below it is *the* optimum, so no solver is called.

Ties (``ties="perturb"``, the default): plans of equal value would otherwise be chosen by
the solver, differently by each backend. Each x[t, s] earns ``TIE_SECTOR`` rho(s) and each
move costs ``TIE_ARC`` (1 + rho(src, dst)), both times the step's largest |reward|, with rho a
fixed hash in [0, 1) of the sector (or arc). The optimum is then unique but for plans whose
values differ by less than about N (TIE_SECTOR + 2 TIE_ARC) of the largest reward, so every
backend returns the same plan; among plans of equal value it moves least. ``ties="solver"``
leaves the thesis's objective exactly as it is and the choice to the solver.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np
import scipy.sparse as sp

from tournament.arrays import unique_ints
from tournament.game.arena import Arena
from tournament.game.team import Team
from tournament.planning.feedback import moves

TIES = ("perturb", "solver")
TIE_SECTOR = 1e-5
"""Weight of a sector's tie value rho(s) in [0, 1), relative to the step's largest reward."""
TIE_ARC = 1e-6
"""Cost of a move, times 1 + rho(src, dst), relative to the step's largest reward."""
REDUCTIONS = ("bounds", "reach", "none")
WHOLE_SHARE = 0.5
"""A region holding at least this share of the team's sectors is planned on all of them, with
tables cached per arena (a smaller one is cut out of them, for sweeps of its own size)."""
DENSE_REGION = 2048
"""Up to this many sectors the region is read from a cached table of distances over the
team's moves; beyond, a BFS finds it touching only the region."""


def tie_value(a: np.ndarray, b: np.ndarray | int = 0) -> np.ndarray:
    """A fixed pseudo-random value in [0, 1) per integer pair (the splitmix64 finaliser)."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=np.int64).astype(np.uint64),
                               np.asarray(b, dtype=np.int64).astype(np.uint64))
    with np.errstate(over="ignore"):
        z = a * np.uint64(0x9E3779B97F4A7C15) + b * np.uint64(0xD1B54A32D192ED03)
        z = z + np.uint64(0x2545F4914F6CDD1D)
        z ^= z >> np.uint64(30)
        z *= np.uint64(0xBF58476D1CE4E5B9)
        z ^= z >> np.uint64(27)
        z *= np.uint64(0x94D049BB133111EB)
        z ^= z >> np.uint64(31)
    return (z >> np.uint64(11)).astype(np.float64) / 2.0**53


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

    @cached_property
    def arc_key(self) -> np.ndarray:
        """src * sectors + dst of each arc, sorted: ``searchsorted`` finds an arc's index."""
        src, dst = self.arcs
        return src * self.arena.n_sectors + dst

    @property
    def n_arcs(self) -> int:
        """Number of arcs."""
        return len(self.arcs[0])

    def arc_index(self, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
        """Index of each (src, dst) arc (which must exist)."""
        return np.searchsorted(self.arc_key, np.asarray(src) * self.arena.n_sectors + dst)

    @cached_property
    def tables(self) -> tuple[np.ndarray, np.ndarray]:
        """(out, into), each (neighbourhood + 1, sectors): column s lists the sectors one move
        away from / towards s, staying included, padded with s itself (for max-plus sweeps; a
        repeated entry does not change a maximum). Reductions run over axis 0, which numpy
        vectorises, unlike a short last axis."""
        src, dst = moves(self.arena, self.team)
        n = self.arena.n_sectors
        width = self.arena.neighbourhood + 1
        tables = []
        for key, value in ((src, dst), (dst, src)):
            order = np.lexsort((value, key))
            key, value = key[order], value[order]
            slot = np.arange(len(key)) - np.searchsorted(key, key)
            table = np.repeat(np.arange(n)[:, None], width, axis=1)
            table[key, slot] = value
            tables.append(np.ascontiguousarray(table.T))
        return tables[0], tables[1]


    @cached_property
    def distances(self) -> np.ndarray:
        """(sectors, sectors) moves from each sector to each over the team's moves, as uint16
        (65535: unreachable); only for arenas of at most ``DENSE_REGION`` sectors."""
        from scipy.sparse import csgraph

        n = self.arena.n_sectors
        src, dst = self.arcs
        graph = sp.csr_matrix((np.ones(len(src)), (src, dst)), shape=(n, n))
        dist = csgraph.shortest_path(graph, unweighted=True, directed=True)
        return np.where(np.isfinite(dist), dist, 65535).astype(np.uint16)

    @cached_property
    def whole_region(self) -> Region:
        """Every sector the team may stand on as one region, with its unit move costs."""
        sectors = np.flatnonzero(self.arena.free_mask)
        cut = _cut_tables(self, sectors)
        cut_costs = _move_costs(self, cut, 1.0)
        for shared in (sectors, cut.out, cut.into, *cut_costs):  # every step reads them
            shared.flags.writeable = False
        return Region(sectors, np.zeros(len(sectors), dtype=np.int64), cut.out, cut.into,
                      cut_costs)

    @cached_property
    def tie_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The tie rule's values: rho(s) per sector, and 1 + rho(src, dst) per slot of the
        ``out`` and ``into`` tables (0 where the slot is staying)."""
        out_t, in_t = self.tables
        here = np.arange(self.arena.n_sectors)[None, :]
        sector = tie_value(here[0], 1)
        out_cost = np.where(out_t == here, 0.0, 1.0 + tie_value(here, out_t))
        in_cost = np.where(in_t == here, 0.0, 1.0 + tie_value(in_t, here))
        return sector, out_cost, in_cost


def team_graph(arena: Arena, team: Team) -> TeamGraph:
    """The team's arc structure, cached per arena."""
    return arena.cached(("team_graph", team), lambda: TeamGraph(arena, team))


@dataclass(frozen=True, eq=False)
class Region:
    """The sectors one type can reach within the horizon, as a graph of its own.

    ``out`` and ``into`` are the team's move tables in local indices; a neighbour outside
    the region is replaced by the sector itself (staying), which no sweep can tell apart
    from a sector the type never reaches in time. ``out`` is stored column-major (its
    transpose contiguous, for the row-wise argmax of ``best_to_go``), ``into`` row-major
    (for the max over axis 0 of ``best_so_far``).
    """

    sectors: np.ndarray
    """Global ids, sorted."""
    first: np.ndarray
    """The first stage at which each sector can be reached (horizon + 1: not in time)."""
    out: np.ndarray
    into: np.ndarray
    unit_costs: tuple[np.ndarray, np.ndarray] | None = None
    """The tie rule's move costs per slot of ``out`` and ``into`` for a weight of 1, where
    they are kept with the tables (the team's whole region)."""

    @property
    def size(self) -> int:
        """Sectors in the region."""
        return len(self.sectors)

    def local(self, sectors: np.ndarray) -> np.ndarray:
        """Local index of global sectors that lie in the region."""
        return np.searchsorted(self.sectors, sectors)


def region(graph: TeamGraph, starts: np.ndarray, horizon: int, whole: bool = False) -> Region:
    """The region of units at ``starts``: a BFS over the team's moves, ``horizon`` deep.

    ``whole``: every sector the team may stand on, reachable in time or not (the unreduced
    model, kept for checking the reductions).
    """
    out_t = graph.tables[0]
    n = graph.arena.n_sectors
    starts = np.asarray(starts, dtype=np.int64)
    if whole:
        everywhere = graph.whole_region
        return Region(everywhere.sectors, np.zeros(everywhere.size, dtype=np.int64),
                      everywhere.out, everywhere.into, everywhere.unit_costs)
    if n <= DENSE_REGION:  # a cached table beats a BFS's many small steps
        nearest = graph.distances[starts].min(axis=0)
        within = nearest <= horizon
        everywhere = graph.whole_region
        if np.count_nonzero(within) >= WHOLE_SHARE * everywhere.size:
            # Most of the arena: its cached tables cost less than cutting them to the region
            # (the sector-stages reached too late are never kept).
            first = np.minimum(nearest[everywhere.sectors], horizon + 1).astype(np.int64)
            return Region(everywhere.sectors, first, everywhere.out, everywhere.into,
                          everywhere.unit_costs)
        sectors = np.flatnonzero(within)
        first = nearest[sectors].astype(np.int64)
    else:
        starts = unique_ints(starts)
        first_of = np.full(n, horizon + 1, dtype=np.int64)
        first_of[starts] = 0
        frontier = starts
        for t in range(1, horizon + 1):
            nxt = out_t[:, frontier].ravel()
            nxt = nxt[first_of[nxt] > t]
            if len(nxt) == 0:
                break
            first_of[nxt] = t
            frontier = unique_ints(nxt)
        sectors = np.flatnonzero(first_of <= horizon)
        first = first_of[sectors]
    cut = _cut_tables(graph, sectors)
    return Region(sectors, first, cut.out, cut.into)


def _cut_tables(graph: TeamGraph, sectors: np.ndarray) -> Region:
    """The team's move tables on ``sectors`` in local indices (``first`` left at 0)."""
    out_t, in_t = graph.tables
    m = len(sectors)
    loc = np.full(graph.arena.n_sectors, -1, dtype=np.int64)
    loc[sectors] = np.arange(m)
    own = np.arange(m)[None, :]
    tables = []
    layouts: tuple[tuple[np.ndarray, Literal["F", "C"]], ...] = ((out_t, "F"), (in_t, "C"))
    for table, order in layouts:
        local = loc[table[:, sectors]]
        tables.append(np.asarray(np.where(local < 0, own, local), order=order))
    return Region(sectors, np.zeros(m, dtype=np.int64), tables[0], tables[1])


def best_to_go(reward: np.ndarray, out: np.ndarray, cost: np.ndarray,
               blocked: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """B[t, s], the most one unit at (t, s) can still collect, t = 0..N (-inf: nothing), and
    C[t, s], the next sector of a best path from there, t = 0..N-1.

    ``reward`` (N, m) is earned at stages 1..N (row t >= 1 includes (t, s)'s own reward),
    ``cost`` (slots, m) is charged per move of the table ``out``; ``blocked`` sector-stages
    are closed. Of equally good moves the first in ``out`` is taken.
    """
    horizon, m = reward.shape
    # Row s of the transposed tables holds s's options: a row-wise argmax, then one flat
    # take per result, costs less than picking out of the (slots, m) layout.
    out_t, cost_t = np.ascontiguousarray(out.T), np.ascontiguousarray(cost.T)
    flat_out = out_t.ravel()
    row_start = np.arange(0, out_t.size, out_t.shape[1])
    value = np.empty((horizon + 1, m))
    choice = np.empty((horizon, m), dtype=np.int64)
    value[horizon] = reward[horizon - 1]
    if blocked is not None:
        value[horizon][blocked[horizon]] = -np.inf
    for t in range(horizon - 1, -1, -1):
        options = value[t + 1].take(out_t)
        options -= cost_t
        pick = options.argmax(axis=1)
        pick += row_start
        flat_out.take(pick, out=choice[t])
        options.ravel().take(pick, out=value[t])
        if t >= 1:
            value[t] += reward[t - 1]
        if blocked is not None:
            value[t][blocked[t]] = -np.inf
    return value, choice


def best_so_far(starts: np.ndarray, initial: np.ndarray, reward: np.ndarray, into: np.ndarray,
                cost: np.ndarray) -> np.ndarray:
    """F[t, s]: the most any unit i, from local ``starts[i]`` with ``initial[i]`` already
    collected, can have collected on reaching (t, s) (-inf: none can be there). ``cost``
    (slots, m) is charged per move of ``into``.

    One sweep serves every unit: the max-plus recursion is linear, so the best over units of
    (unit i's own best + initial[i]) is the recursion started from all of them at once."""
    horizon, m = reward.shape
    value = np.full((horizon + 1, m), -np.inf)
    np.maximum.at(value[0], starts, initial)
    for t in range(1, horizon + 1):
        options = value[t - 1][into]
        options -= cost
        options.max(axis=0, out=value[t])
        value[t] += reward[t - 1]
    return value


def best_paths(choice: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """(units, N + 1): the local sectors, stage by stage, of each unit's best path."""
    horizon = choice.shape[0]
    paths = np.empty((len(starts), horizon + 1), dtype=np.int64)
    paths[:, 0] = starts
    for t in range(horizon):
        paths[:, t + 1] = choice[t][paths[:, t]]
    return paths


@dataclass(eq=False)
class TypeProblem:
    """One type's part of a step: its region, rewards, kept sector-stages and, where the
    bounds reduction proved one, its optimal plan."""

    graph: TeamGraph
    region: Region
    starts: np.ndarray
    """Local sectors of the type's units."""
    reward: np.ndarray
    """(N, m): the objective's reward of x[t + 1] per region sector, tie term included."""
    out_cost: np.ndarray
    into_cost: np.ndarray
    node: np.ndarray | None = None
    """(N + 1, m): the kept sector-stages."""
    paths: np.ndarray | None = None
    """(units, N + 1) local sectors of a proven optimal plan, else None."""

    @property
    def kept(self) -> np.ndarray:
        """``node``, which ``reduce`` sets before anything reads it."""
        if self.node is None:
            raise ValueError("the problem's sector-stages are not reduced yet")
        return self.node

    @property
    def horizon(self) -> int:
        """N."""
        return self.reward.shape[0]

    @property
    def proven(self) -> bool:
        """Whether the bounds reduction found the optimum itself."""
        return self.paths is not None


def _move_costs(graph: TeamGraph, reg: Region, weight: float) -> tuple[np.ndarray, np.ndarray]:
    """Per slot of ``out`` / ``into``: the tie cost of the move (0 for staying)."""
    if weight == 0.0:
        return np.zeros(reg.out.shape, order="F"), np.zeros(reg.into.shape)
    if reg.unit_costs is not None:
        return reg.unit_costs[0] * weight, reg.unit_costs[1] * weight
    _, out_cost, in_cost = graph.tie_tables
    own = np.arange(reg.size)[None, :]
    return (np.asarray(np.where(reg.out == own, 0.0, weight * out_cost[:, reg.sectors]),
                       order="F"),
            np.asarray(np.where(reg.into == own, 0.0, weight * in_cost[:, reg.sectors]),
                       order="C"))


def _free_walk(problem: TypeProblem, togo: np.ndarray, blocked: np.ndarray,
               start: int) -> tuple[float, np.ndarray] | None:
    """From local ``start``, step by step the move best by the unblocked values ``togo``
    among those into free sector-stages: the path and its value, or None at a dead end."""
    out_t, cost_t, reward = problem.region.out.T, problem.out_cost.T, problem.reward
    horizon = reward.shape[0]
    path = np.empty(horizon + 1, dtype=np.int64)
    path[0] = here = start
    value = 0.0
    for t in range(horizon):
        options = out_t[here]
        score = togo[t + 1].take(options)
        score -= cost_t[here]
        score[blocked[t + 1].take(options)] = -np.inf
        slot = int(score.argmax())
        if score[slot] == -np.inf:
            return None
        here = int(options[slot])
        value += float(reward[t, here] - cost_t[path[t], slot])
        path[t + 1] = here
    return value, path


def _greedy(problem: TypeProblem, togo: np.ndarray,
            choice: np.ndarray) -> tuple[float, np.ndarray | None]:
    """A feasible objective value (a lower bound on the optimum, in reward terms) and its plan.

    If the units' individually best paths share no sector-stage they are jointly optimal;
    otherwise units take, one after the other, a path among the sector-stages still free:
    their own best path if it is, else the walk that follows the unblocked values
    (``_free_walk``), else their best free path by a sweep (-inf and no plan if one is left
    with none). Any feasible plan's value is a valid bound; the walk costs a fraction of a
    sweep and measured 1.5 % more kept sector-stages.
    """
    starts, reward = problem.starts, problem.reward
    out, cost = problem.region.out, problem.out_cost
    horizon, m = reward.shape
    paths = best_paths(choice, starts)
    stage_sector = paths + np.arange(horizon + 1)[None, :] * m
    if len(starts) == 1 or len(unique_ints(stage_sector)) == stage_sector.size:
        return float(togo[0][starts].sum()), paths
    blocked = np.zeros((horizon + 1, m), dtype=bool)
    blocked[0, starts] = True
    total = 0.0
    stages = np.arange(horizon + 1)
    for i in np.argsort(-togo[0][starts], kind="stable"):
        blocked[0, starts[i]] = False
        if not blocked[stages, paths[i]].any():
            total += float(togo[0][starts[i]])
        elif (walked := _free_walk(problem, togo, blocked, starts[i])) is not None:
            total += walked[0]
            paths[i] = walked[1]
        else:
            free, free_choice = best_to_go(reward, out, cost, blocked)
            if not np.isfinite(free[0, starts[i]]):
                return -np.inf, None
            total += float(free[0, starts[i]])
            paths[i] = best_paths(free_choice, starts[i : i + 1])[0]
        blocked[stages, paths[i]] = True
    return total, paths


def bound_mask(problem: TypeProblem, unique: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """(N + 1, m): the sector-stages some optimal solution may use, and the greedy plan if
    it is optimal. ``unique``: the optimum is known to be unique (the tie rule), so a proven
    plan's own sector-stages are all that is kept.

    With one path per unit (the flow decomposes so), a solution through (t, s) by unit i is
    worth at most P_i(t, s) + sum of the other units' best values, P_i being unit i's best
    path through (t, s). If that is below the value L of a feasible solution (found
    greedily), no optimal solution uses (t, s): dropping it leaves the optimum unchanged.
    """
    starts, reward, reg = problem.starts, problem.reward, problem.region
    togo, choice = best_to_go(reward, reg.out, problem.out_cost)
    best = togo[0][starts]
    total = float(best.sum())
    lower, paths = _greedy(problem, togo, choice)
    if not np.isfinite(lower):
        return np.ones_like(togo, dtype=bool), None
    tol = 1e-9 * (1.0 + abs(lower))
    if lower >= total - tol and unique:
        kept = np.zeros(togo.shape, dtype=bool)
        kept[np.arange(togo.shape[0])[None, :], paths] = True
        return kept, paths
    own = np.vstack([np.zeros((1, reward.shape[1])), reward])  # counted in both sweeps
    # unit i through (t, s), plus the others' best: its best so far there + (total - its best)
    through = best_so_far(starts, total - best, reward, reg.into, problem.into_cost)
    kept = through + (togo - own) >= lower - tol
    return kept, (paths if lower >= total - tol else None)


def type_problem(graph: TeamGraph, horizon: int, starts: np.ndarray, reward: np.ndarray,
                 reduction: str, tie_scale: float) -> TypeProblem:
    """One type's reduced problem. ``tie_scale``: the tie rule's unit (0 leaves ties to the
    solver); the greedy shortcut is taken only under the tie rule, where the optimum is one."""
    starts = np.asarray(starts, dtype=np.int64)
    reg = region(graph, starts, horizon, whole=reduction == "none")
    local_starts = reg.local(starts)
    local_reward = np.ascontiguousarray(np.asarray(reward, dtype=np.float64)[:, reg.sectors])
    if tie_scale:
        local_reward = local_reward + (tie_scale * TIE_SECTOR) * graph.tie_tables[0][reg.sectors]
    out_cost, into_cost = _move_costs(graph, reg, tie_scale * TIE_ARC)
    problem = TypeProblem(graph, reg, local_starts, local_reward, out_cost, into_cost)
    reach = reg.first[None, :] <= np.arange(horizon + 1)[:, None]
    if reduction == "none":
        reach[0] = False
        reach[0, local_starts] = True
        problem.node = reach
        return problem
    if reduction == "reach":
        problem.node = reach
        return problem
    kept, proven = bound_mask(problem, unique=bool(tie_scale))
    kept &= reach
    kept[0] = reach[0]  # the starts themselves are always kept
    problem.node = kept
    if tie_scale:
        problem.paths = proven
    return problem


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
    offset: float = 0.0
    """Constant added to the objective (the l1 objective's terms for dropped sectors)."""
    scale: float = 1.0
    """The objective is divided by this (its largest coefficient), so that solver tolerances
    mean the same for rewards of any size; a solver's value times ``scale`` is the LP's."""

    @property
    def n_vars(self) -> int:
        """Variables."""
        return self.matrix.shape[1]

    @property
    def n_rows(self) -> int:
        """Constraints."""
        return self.matrix.shape[0]


def kept_moves(problem: TypeProblem, stays: bool) -> tuple[np.ndarray, ...]:
    """(t, local src, local dst, tie cost) of every move between kept sector-stages,
    t = 0..N-1: the real arcs in stage, src, dst order, then with ``stays`` staying (cost 0)
    in stage, sector order."""
    node, out = problem.kept, problem.region.out
    t, s = np.nonzero(node[:-1])
    dst = out[:, s]  # (slots, kept); a column's slots are sorted by sector
    j, slot = np.nonzero((node[t + 1, dst] & (dst != s)).T)
    mt, ms, md = t[j], s[j], dst[slot, j]
    cost = problem.out_cost[slot, ms]
    if stays:
        stay = node[t + 1, s]
        mt = np.concatenate([mt, t[stay]])
        ms = np.concatenate([ms, s[stay]])
        md = np.concatenate([md, s[stay]])
        cost = np.concatenate([cost, np.zeros(int(stay.sum()))])
    return mt, ms, md, cost


def _type_block(problem: TypeProblem) -> dict[str, np.ndarray]:
    """One type's rows and columns, in the layout of the unreduced model (columns x[1..N]
    then u[0..N-1], rows dynamics then continuity, each by stage then global sector or arc),
    with only the kept ones present."""
    graph, reg, node = problem.graph, problem.region, problem.kept
    horizon, m = problem.reward.shape
    sectors = reg.sectors
    # x columns (t, s), t = 1..N, and the moves u[t] between kept sector-stages
    xt, xs = np.nonzero(node[1:])
    xt = xt + 1
    mt, ms, md, move_cost = kept_moves(problem, stays=False)
    arc = graph.arc_index(sectors[ms], sectors[md])
    # Both are already in the unreduced model's order (stage, then sector or arc; the
    # region's sectors are sorted), x before u and dynamics before continuity.
    n_cols = len(xt) + len(mt)
    x_col = np.arange(len(xt))
    u_col = len(xt) + np.arange(len(mt))
    ct, cs = np.nonzero(node[:-1])
    n_rows = len(xt) + len(ct)
    dyn_row = np.arange(len(xt))
    cont_row = len(xt) + np.arange(len(ct))
    node_id = np.full(node.shape, -1, dtype=np.int64)
    node_id[1:][node[1:]] = np.arange(len(xt))  # x index of (t, s), t >= 1
    cont_id = np.full((horizon, m), -1, dtype=np.int64)
    cont_id[node[:-1]] = np.arange(len(ct))
    rows, cols, vals = [], [], []
    # x[t, s]: +1 in its dynamics row; -1 in the next dynamics row and its continuity row
    rows.append(dyn_row)
    cols.append(x_col)
    vals.append(np.ones(len(xt)))
    has_next = xt < horizon
    nxt = node_id[np.minimum(xt + 1, horizon), xs]
    both = has_next & (nxt >= 0)
    rows.append(dyn_row[nxt[both]])
    cols.append(x_col[both])
    vals.append(-np.ones(int(both.sum())))
    rows.append(cont_row[cont_id[xt[has_next], xs[has_next]]])
    cols.append(x_col[has_next])
    vals.append(-np.ones(int(has_next.sum())))
    # u[t, a]: +1 in continuity (t, src); -1 in dynamics (t + 1, dst); +1 in dynamics
    # (t + 1, src) where that row is kept
    rows.append(cont_row[cont_id[mt, ms]])
    cols.append(u_col)
    vals.append(np.ones(len(mt)))
    rows.append(dyn_row[node_id[mt + 1, md]])
    cols.append(u_col)
    vals.append(-np.ones(len(mt)))
    src_next = node_id[mt + 1, ms]
    keep = src_next >= 0
    rows.append(dyn_row[src_next[keep]])
    cols.append(u_col[keep])
    vals.append(np.ones(int(keep.sum())))
    row = np.concatenate(rows)
    col = np.concatenate(cols)
    val = np.concatenate(vals)
    order = np.argsort(row * n_cols + col, kind="stable")
    # scipy keeps 32-bit indices where they fit and would otherwise copy them down itself
    index = np.int32 if max(len(row), n_cols) < 2**31 else np.int64
    indptr = np.zeros(n_rows + 1, dtype=index)
    np.cumsum(np.bincount(row, minlength=n_rows), out=indptr[1:])
    matrix = sp.csr_matrix((val[order], col[order].astype(index), indptr),
                           shape=(n_rows, n_cols))
    # right-hand sides: x[0] in the t = 0 dynamics and continuity rows
    x0 = np.zeros(m)
    np.add.at(x0, problem.starts, 1.0)
    rhs = np.zeros(n_rows)
    first = xt == 1
    rhs[dyn_row[first]] = x0[xs[first]]
    first_c = ct == 0
    rhs[cont_row[first_c]] = x0[cs[first_c]]
    equality = np.zeros(n_rows, dtype=bool)
    equality[dyn_row] = True
    equality[cont_row] = ~node[ct + 1, cs]  # staying impossible: everything moves on
    objective = np.zeros(n_cols)
    objective[x_col] = -problem.reward[xt - 1, xs]
    objective[u_col] = move_cost
    is_x = np.zeros(n_cols, dtype=bool)
    is_x[x_col] = True
    first_u = mt == 0
    return {
        "matrix": matrix, "rhs": rhs, "equality": equality, "objective": objective,
        "var_ub": np.where(is_x, 1.0, np.inf),
        "x": (x_col, xt, sectors[xs]), "u0": (u_col[first_u], arc[first_u]),
    }


def build_lp(problems: list[TypeProblem]) -> ReducedLP:
    """The reduced LP: minimise -sum_t reward[t] . x[t] (+ the tie costs of the moves) for
    every type, stacked block-diagonally."""
    blocks = [_type_block(p) for p in problems]
    x_index, u0_index = [], []
    base = 0
    for block in blocks:
        cols, t, s = block["x"]
        x_index.append((cols + base, t, s))
        u_cols, arcs = block["u0"]
        u0_index.append((u_cols + base, arcs))
        base += block["matrix"].shape[1]
    rhs = np.concatenate([b["rhs"] for b in blocks])
    equality = np.concatenate([b["equality"] for b in blocks])
    objective = np.concatenate([b["objective"] for b in blocks])
    scale = float(np.abs(objective).max()) if len(objective) else 0.0
    scale = scale if scale > 0 else 1.0
    matrices = [b["matrix"] for b in blocks]
    return ReducedLP(
        matrix=sp.block_diag(matrices, format="csr") if len(blocks) > 1 else matrices[0],
        row_lb=np.where(equality, rhs, -np.inf),
        row_ub=rhs,
        var_lb=np.zeros(base),
        var_ub=np.concatenate([b["var_ub"] for b in blocks]),
        objective=objective / scale,
        x_index=x_index,
        u0_index=u0_index,
        is_equality=equality,
        horizon=problems[0].horizon,
        scale=scale,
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
        offset += float(e.sum() - e[t - 1, s].sum())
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
