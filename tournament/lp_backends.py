"""Solvers for the planning LP: GLOP (default), HiGHS, an exact min-cost flow, and the MILP.

Every backend returns the same ``Solution``: the optimal objective in the thesis's sign, the
first-stage flows u*[0] and levels x*[1] per resource type, and what it cost to get them.
A status other than optimal raises ``PlanningError``, which the engine records as a
strategy error: a planner never makes a silent move on a failed solve.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from tournament.arena import Arena
from tournament.errors import TournamentError
from tournament.feedback import moves
from tournament.lp_model import ReducedLP, team_graph
from tournament.strategy import Team

GLOP_PARAMETERS = "use_dual_simplex: true"
"""Measured here about 15-25 % faster than the primal default on these LPs (SPEC section 8)."""


class PlanningError(TournamentError):
    """The solver did not return an optimal plan."""


@dataclass
class Solution:
    """What a backend found for one planning step."""

    status: str
    objective: float
    u0: list[np.ndarray]
    """Per type: u*[0] over the team's arcs (zeros where a variable was dropped)."""
    x: list[np.ndarray]
    """Per type: the planned levels x*[1..N], shape (N, sectors)."""
    build_s: float
    solve_s: float
    variables: int
    constraints: int


def _unpack(lp: ReducedLP, values: np.ndarray, n_arcs: int, n_sectors: int):
    u0, levels = [], []
    horizon = lp.horizon
    for (u_cols, arcs), (x_cols, t, s) in zip(lp.u0_index, lp.x_index, strict=True):
        u = np.zeros(n_arcs)
        u[arcs] = values[u_cols]
        x = np.zeros((horizon, n_sectors))
        x[t - 1, s] = values[x_cols]
        u0.append(u)
        levels.append(x)
    return u0, levels


def solve_glop(arena: Arena, team: Team, lp: ReducedLP, build_s: float) -> Solution:
    """OR-Tools GLOP, the model filled straight from the sparse arrays."""
    return _solve_model_builder(arena, team, lp, build_s, "glop", GLOP_PARAMETERS, "GLOP")


def _solve_model_builder(arena: Arena, team: Team, lp: ReducedLP, build_s: float, solver_name: str,
                         parameters: str, label: str, integral: bool = False) -> Solution:
    """Fill an OR-Tools model from the arrays, solve it and unpack the first stage."""
    from ortools.linear_solver.python import model_builder_helper as mbh

    t0 = time.perf_counter()
    model = mbh.ModelBuilderHelper()
    model.fill_model_from_sparse_data(lp.var_lb, lp.var_ub, lp.objective, lp.row_lb, lp.row_ub,
                                      lp.matrix)
    if integral:  # the reference backend: per-variable integrality is fine
        for cols, _, _ in lp.x_index:
            for c in cols.tolist():
                model.set_var_integrality(c, True)
    solver = mbh.ModelSolverHelper(solver_name)
    if parameters:
        solver.set_solver_specific_parameters(parameters)
    build_s += time.perf_counter() - t0
    t1 = time.perf_counter()
    solver.solve(model)
    solve_s = time.perf_counter() - t1
    status = solver.status()
    if status != mbh.SolveStatus.OPTIMAL:
        raise PlanningError(f"{label} returned {status.name}: {solver.status_string()}")
    values = np.asarray(solver.variable_values())
    u0, x = _unpack(lp, values, team_graph(arena, team).n_arcs, arena.n_sectors)
    return Solution("optimal", float(solver.objective_value()) + lp.offset, u0, x, build_s,
                    solve_s, lp.n_vars, lp.n_rows)


def solve_highs(arena: Arena, team: Team, lp: ReducedLP, build_s: float) -> Solution:
    """scipy's HiGHS (``linprog``, method "highs") on the same arrays: an independent check."""
    from scipy.optimize import linprog

    t0 = time.perf_counter()
    eq, ub = lp.is_equality, ~lp.is_equality
    a_eq, a_ub = lp.matrix[eq], lp.matrix[ub]
    bounds = np.column_stack([lp.var_lb, np.where(np.isinf(lp.var_ub), np.nan, lp.var_ub)])
    build_s += time.perf_counter() - t0
    t1 = time.perf_counter()
    result = linprog(lp.objective, A_ub=a_ub, b_ub=lp.row_ub[ub], A_eq=a_eq, b_eq=lp.row_ub[eq],
                     bounds=[(lo, None if np.isnan(hi) else hi) for lo, hi in bounds],
                     method="highs")
    solve_s = time.perf_counter() - t1
    if result.status != 0:
        raise PlanningError(f"HiGHS returned status {result.status}: {result.message}")
    u0, x = _unpack(lp, result.x, team_graph(arena, team).n_arcs, arena.n_sectors)
    return Solution("optimal", float(result.fun) + lp.offset, u0, x, build_s, solve_s,
                    lp.n_vars, lp.n_rows)


def solve_milp(arena: Arena, team: Team, lp: ReducedLP, build_s: float) -> Solution:
    """The mixed-integer problem (4.8)/(4.26): x binary, u continuous, solved by SCIP."""
    return _solve_model_builder(arena, team, lp, build_s, "scip", "", "SCIP", integral=True)


INT64_SAFE = 2**62
COST_RESOLUTION = 2.0**28
"""The largest scaled cost: fine enough that rounding moves the optimum by at most about
N k 2^-29 of the largest reward, coarse enough to keep cost scaling's phases few."""


def solve_flow(
    arena: Arena,
    team: Team,
    horizon: int,
    starts_per_type: list[np.ndarray],
    rewards_per_type: list[np.ndarray],
    *,
    reduction: str = "reach",
) -> Solution:
    """OR-Tools SimpleMinCostFlow on the time-expanded network (exact and integral).

    Nodes: each start, and an in/out pair per kept sector-stage (t, s), t = 1..N, joined by
    an arc of capacity 1 costing -reward[t, s] (the x <= 1 of (4.2)); move arcs, staying
    included, join kept (t, s) to kept (t + 1, s'); every stage-N node drains into one sink.
    The kept sector-stages are those of the LP's ``reduction`` (``tournament.lp_model``).
    Each type's units are one commodity: the per-unit model solves one network per unit.

    Costs must be integers: rewards are multiplied by the power of two that brings the largest
    to about 2^28 (``COST_RESOLUTION``; never so far that max|cost| * (nodes + 1) passes 2^62,
    OR-Tools' cost-scaling bound). Rounding then moves a path's value by at most
    N k 2^-29 of the largest reward (below 1e-7 at thesis size); the objective is recomputed
    from the integral flows with the real rewards.
    """
    from ortools.graph.python import min_cost_flow

    from tournament.lp_model import node_masks

    graph = team_graph(arena, team)
    n = arena.n_sectors
    src_m, dst_m = moves(arena, team)
    arc_src, arc_dst = graph.arcs
    arc_key = arc_src * n + arc_dst
    u0_all, x_all = [], []
    objective = 0.0
    build_s = solve_s = 0.0
    variables = constraints = 0
    for starts, reward in zip(starts_per_type, rewards_per_type, strict=True):
        t0 = time.perf_counter()
        starts = np.asarray(starts, dtype=np.int64)
        reward = np.asarray(reward, dtype=np.float64)
        node = node_masks(graph, starts, reward, reduction)
        # Node numbering: kept stage-t sector s has in = 2 * id(t, s), out = 2 * id + 1,
        # id running over the kept sector-stages, t = 0 first (its in-nodes are unused).
        counts = node.sum(axis=1)
        node_id = np.full(node.shape, -1, dtype=np.int64)
        node_id[node] = np.arange(int(counts.sum()))
        sink = 2 * int(counts.sum())
        ok = node[:-1][:, src_m] & node[1:][:, dst_m]
        t_move, m_move = np.nonzero(ok)  # ordered by stage: stage 0 first
        s_from, s_to = src_m[m_move], dst_m[m_move]
        n_moves = len(m_move)
        stage, sector = np.nonzero(node[1:])
        ids = node_id[stage + 1, sector]
        last = np.flatnonzero(node[horizon])
        tail = np.concatenate([2 * node_id[t_move, s_from] + 1, 2 * ids,
                               2 * node_id[horizon, last] + 1])
        head = np.concatenate([2 * node_id[t_move + 1, s_to],
                               2 * ids + 1, np.full(len(last), sink)])
        real_cost = np.concatenate([np.zeros(n_moves), -reward[stage, sector],
                                    np.zeros(len(last))])
        peak = float(np.abs(real_cost).max()) if len(real_cost) else 0.0
        room = min(INT64_SAFE / (sink + 2), COST_RESOLUTION)
        scale = 2.0 ** np.floor(np.log2(room / peak)) if peak > 0 else 1.0
        int_cost = np.round(real_cost * scale).astype(np.int64)
        flow = min_cost_flow.SimpleMinCostFlow()
        flow.add_arcs_with_capacity_and_unit_cost(tail, head, np.ones(len(tail), np.int64),
                                                  int_cost)
        supplies = np.zeros(sink + 1, dtype=np.int64)
        supplies[2 * node_id[0, starts] + 1] = 1
        supplies[sink] = -len(starts)
        flow.set_nodes_supplies(np.arange(sink + 1), supplies)
        build_s += time.perf_counter() - t0
        t1 = time.perf_counter()
        status = flow.solve()
        solve_s += time.perf_counter() - t1
        if status != flow.OPTIMAL:
            raise PlanningError(f"SimpleMinCostFlow returned status {status}")
        flows = np.asarray(flow.flows(np.arange(len(tail))), dtype=np.float64)
        through = slice(n_moves, n_moves + len(ids))
        objective += float(flows[through] @ real_cost[through])
        moved = flows[:n_moves]
        first = t_move == 0
        f0, from0, to0 = moved[first], s_from[first], s_to[first]
        real = from0 != to0
        u0 = np.zeros(graph.n_arcs)
        u0[np.searchsorted(arc_key, from0[real] * n + to0[real])] = f0[real]
        x = np.zeros((horizon, n))
        x[stage, sector] = flows[through]
        u0_all.append(u0)
        x_all.append(x)
        variables += len(tail)
        constraints += sink + 1
    return Solution("optimal", objective, u0_all, x_all, build_s, solve_s, variables,
                    constraints)


LP_SOLVERS: dict[str, Callable[[Arena, Team, ReducedLP, float], Solution]] = {
    "glop": solve_glop,
    "highs": solve_highs,
    "milp": solve_milp,
}
BACKENDS = ("glop", "highs", "flow", "milp")
