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

from tournament.errors import TournamentError
from tournament.game.arena import Arena
from tournament.game.team import Team
from tournament.planning.lp_model import (
    ReducedLP,
    TypeProblem,
    add_l1_objective,
    build_lp,
    kept_moves,
    team_graph,
    type_problem,
)
from tournament.planning.rounding import is_integral

GLOP_PARAMETERS = ("use_dual_simplex: true, use_preprocessing: false, "
                   "primal_feasibility_tolerance: 1e-10, dual_feasibility_tolerance: 1e-10")
"""Dual simplex without presolve: on the reduced LPs of real thesis-300 states, 1.26 ms median
against 1.57 ms with presolve and 1.66 ms for GLOP's defaults, and a shorter tail
(``benchmarks/test_planners.py``, docs/findings). The tolerances are tightened from 1e-8 so
that the tie rule's smallest differences (``tournament.planning.lp_model``) are told apart."""


class PlanningError(TournamentError):
    """The solver did not return an optimal plan."""


Levels = tuple[np.ndarray, np.ndarray, np.ndarray]
"""(stage t = 1..N, sector, level) of the non-zero planned levels of one type."""
Flows = tuple[np.ndarray, np.ndarray]
"""(arc, flow) of the non-zero first-stage flows u*[0] of one type, by arc."""


def _flows(arcs: np.ndarray, values: np.ndarray) -> Flows:
    nz = np.abs(values) > 1e-12
    order = np.argsort(arcs[nz], kind="stable")
    return arcs[nz][order], values[nz][order]


@dataclass
class Solution:
    """What a backend found for one planning step."""

    status: str
    objective: float
    u0: list[Flows]
    """Per type: the non-zero u*[0] over the team's arcs."""
    levels: list[Levels]
    """Per type: the planned levels x*[1..N], sparse."""
    n_sectors: int
    horizon: int
    build_s: float
    solve_s: float
    variables: int
    constraints: int
    proven: int = 0
    """Types whose plan the bounds reduction proved optimal (no solver call for them)."""
    integral: bool = True
    """Whether every planned flow and level is integral (to ``INTEGRAL_TOL``)."""
    backend: str = ""
    """The backend that solved what the reduction did not ("" if nothing was left)."""

    @property
    def x(self) -> list[np.ndarray]:
        """Per type: the planned levels x*[1..N], dense, shape (N, sectors)."""
        out = []
        for t, s, v in self.levels:
            dense = np.zeros((self.horizon, self.n_sectors))
            dense[t - 1, s] = v
            out.append(dense)
        return out


@dataclass
class _Part:
    """A backend's answer for the types it was given."""

    objective: float
    u0: list[Flows]
    levels: list[Levels]
    build_s: float
    solve_s: float
    variables: int
    constraints: int
    integral: bool = True


def _unpack(lp: ReducedLP, values: np.ndarray) -> tuple[list, list, bool]:
    u0, levels = [], []
    for (u_cols, arcs), (x_cols, t, s) in zip(lp.u0_index, lp.x_index, strict=True):
        v = values[x_cols]
        nz = np.abs(v) > 1e-12
        u0.append(_flows(arcs, values[u_cols]))
        levels.append((t[nz], s[nz], v[nz]))
    integral = is_integral(values[np.concatenate([c for c, _ in lp.u0_index]
                                                 + [c for c, _, _ in lp.x_index])])
    return u0, levels, integral


def solve_glop(lp: ReducedLP, n_arcs: int) -> _Part:
    """OR-Tools GLOP, the model filled straight from the sparse arrays."""
    return _solve_model_builder(lp, n_arcs, "glop", GLOP_PARAMETERS, "GLOP")


def _solve_model_builder(lp: ReducedLP, n_arcs: int, solver_name: str, parameters: str,
                         label: str, integral: bool = False) -> _Part:
    """Fill an OR-Tools model from the arrays, solve it and unpack the first stage."""
    from ortools.linear_solver.python import model_builder_helper as mbh

    t0 = time.perf_counter()
    model = mbh.ModelBuilderHelper()
    model.fill_model_from_sparse_data(  # OR-Tools' stubs misname the array type
        lp.var_lb, lp.var_ub, lp.objective, lp.row_lb, lp.row_ub, lp.matrix)  # type: ignore[arg-type]
    if integral:  # the reference backend: per-variable integrality is fine
        for cols, _, _ in lp.x_index:
            for c in cols.tolist():
                model.set_var_integrality(c, True)
    solver = mbh.ModelSolverHelper(solver_name)
    if parameters:
        solver.set_solver_specific_parameters(parameters)
    build_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    solver.solve(model)
    solve_s = time.perf_counter() - t1
    status = solver.status()
    if status != mbh.SolveStatus.OPTIMAL:
        raise PlanningError(f"{label} returned {status.name}: {solver.status_string()}")
    u0, levels, integral = _unpack(lp, np.asarray(solver.variable_values()))
    return _Part(float(solver.objective_value()) * lp.scale + lp.offset, u0, levels, build_s,
                 solve_s, lp.n_vars, lp.n_rows, integral)


def solve_highs(lp: ReducedLP, n_arcs: int) -> _Part:
    """scipy's HiGHS (``linprog``, method "highs") on the same arrays: an independent check."""
    from scipy.optimize import linprog

    t0 = time.perf_counter()
    eq, ub = lp.is_equality, ~lp.is_equality
    a_eq, a_ub = lp.matrix[eq], lp.matrix[ub]
    bounds = np.column_stack([lp.var_lb, np.where(np.isinf(lp.var_ub), np.nan, lp.var_ub)])
    build_s = time.perf_counter() - t0
    t1 = time.perf_counter()
    result = linprog(lp.objective, A_ub=a_ub, b_ub=lp.row_ub[ub], A_eq=a_eq, b_eq=lp.row_ub[eq],
                     bounds=[(lo, None if np.isnan(hi) else hi) for lo, hi in bounds],
                     method="highs-ds", options={"primal_feasibility_tolerance": 1e-10,
                                                 "dual_feasibility_tolerance": 1e-10})
    solve_s = time.perf_counter() - t1
    if result.status != 0:
        raise PlanningError(f"HiGHS returned status {result.status}: {result.message}")
    u0, levels, integral = _unpack(lp, result.x)
    return _Part(float(result.fun) * lp.scale + lp.offset, u0, levels, build_s, solve_s,
                 lp.n_vars, lp.n_rows, integral)


def solve_milp(lp: ReducedLP, n_arcs: int) -> _Part:
    """The mixed-integer problem (4.8)/(4.26): x binary, u continuous, solved by SCIP."""
    return _solve_model_builder(lp, n_arcs, "scip", "", "SCIP", integral=True)


INT64_SAFE = 2**62
COST_RESOLUTION = 2.0**36
"""The largest scaled cost: fine enough that the tie rule's move costs (1e-6 of the largest
reward) keep about 16 bits of their tie values, coarse enough to keep cost scaling's phases
few."""


def solve_flow(problems: list[TypeProblem]) -> _Part:
    """OR-Tools SimpleMinCostFlow on the time-expanded network (exact and integral).

    Nodes: each start, and an in/out pair per kept sector-stage (t, s), t = 1..N, joined by
    an arc of capacity 1 costing -reward[t, s] (the x <= 1 of (4.2)); move arcs, staying
    included, join kept (t, s) to kept (t + 1, s') at the move's tie cost; a stage-N
    sector's capacity arc ends in the one sink. The kept sector-stages are those of the
    LP's reduction (``tournament.planning.lp_model``). Each type's units are one commodity: the
    per-unit model solves one network per unit.

    Costs must be integers: costs are multiplied by the power of two that brings the largest
    to about 2^36 (``COST_RESOLUTION``; never so far that max|cost| * (nodes + 1) passes 2^62,
    OR-Tools' cost-scaling bound). Rounding then moves a path's value by at most
    N k 2^-37 of the largest reward; the objective is recomputed from the integral flows with
    the real costs.
    """
    from ortools.graph.python import min_cost_flow

    u0_all, levels_all = [], []
    objective = 0.0
    build_s = solve_s = 0.0
    variables = constraints = 0
    for problem in problems:
        t0 = time.perf_counter()
        graph, reg, node = problem.graph, problem.region, problem.kept
        horizon = problem.horizon
        # Node numbering: kept stage-t sector s has in = 2 * id(t, s), out = 2 * id + 1,
        # id running over the kept sector-stages, t = 0 first (its in-nodes are unused).
        total = int(node.sum())
        node_id = np.full(node.shape, -1, dtype=np.int64)
        node_id[node] = np.arange(total)
        sink = 2 * total
        t_move, s_from, s_to, move_cost = kept_moves(problem, stays=True)
        n_moves = len(t_move)
        stage, sector = np.nonzero(node[1:])
        ids = node_id[stage + 1, sector]
        # a stage-N sector's capacity arc leads straight into the sink
        out_node = np.where(stage == horizon - 1, sink, 2 * ids + 1)
        tail = np.concatenate([2 * node_id[t_move, s_from] + 1, 2 * ids])
        head = np.concatenate([2 * node_id[t_move + 1, s_to], out_node])
        real_cost = np.concatenate([move_cost, -problem.reward[stage, sector]])
        peak = float(np.abs(real_cost).max()) if len(real_cost) else 0.0
        room = min(INT64_SAFE / (sink + 2), COST_RESOLUTION)
        scale = 2.0 ** np.floor(np.log2(room / peak)) if peak > 0 else 1.0
        int_cost = np.round(real_cost * scale).astype(np.int64)
        flow = min_cost_flow.SimpleMinCostFlow()
        flow.add_arcs_with_capacity_and_unit_cost(tail, head, np.ones(len(tail), np.int64),
                                                  int_cost)
        count = np.bincount(problem.starts, minlength=node.shape[1])
        held = np.flatnonzero(count)
        flow.set_nodes_supplies(np.append(2 * node_id[0, held] + 1, sink),
                                np.append(count[held], -len(problem.starts)))
        build_s += time.perf_counter() - t0
        t1 = time.perf_counter()
        status = flow.solve()
        solve_s += time.perf_counter() - t1
        if status != flow.OPTIMAL:
            raise PlanningError(f"SimpleMinCostFlow returned status {status}")
        flows = np.asarray(flow.flows(np.arange(len(tail))), dtype=np.float64)
        objective += float(flows @ real_cost)
        through = flows[n_moves : n_moves + len(ids)]
        moved = flows[:n_moves]
        first = (t_move == 0) & (s_from != s_to) & (moved > 0)
        arcs = graph.arc_index(reg.sectors[s_from[first]], reg.sectors[s_to[first]])
        nz = through > 0
        u0_all.append(_flows(arcs, moved[first]))
        levels_all.append((stage[nz] + 1, reg.sectors[sector[nz]], through[nz]))
        variables += len(tail)
        constraints += sink + 1
    return _Part(objective, u0_all, levels_all, build_s, solve_s, variables, constraints)


def _proven_plan(problem: TypeProblem) -> tuple[Flows, Levels]:
    """u*[0] and the levels of a plan the bounds reduction proved optimal."""
    graph, sectors = problem.graph, problem.region.sectors
    paths = sectors[problem.paths]
    moving = paths[:, 0] != paths[:, 1]
    arcs = graph.arc_index(paths[moving, 0], paths[moving, 1])  # distinct: x[0] <= 1
    u0 = _flows(arcs, np.ones(len(arcs)))
    horizon = paths.shape[1] - 1
    t = np.tile(np.arange(1, horizon + 1), len(paths))
    return u0, (t, paths[:, 1:].ravel(), np.ones(len(t)))


LP_SOLVERS: dict[str, Callable[[ReducedLP, int], _Part]] = {
    "glop": solve_glop,
    "highs": solve_highs,
    "milp": solve_milp,
}
BACKENDS = ("auto", "glop", "highs", "flow", "milp")
AUTO_FLOW_NODES = 200
"""``backend="auto"``: GLOP solves a step whose reduced LP keeps at most this many
sector-stages, the exact min-cost flow a larger one. GLOP's time (building and solving)
grows faster than the flow's: on the 646 LPs the default tournament's LP planners met in 3
seeds, GLOP took 2.1-2.4 times the flow's time up to 100 kept sector-stages, 3.6-3.7 times
at 100-150, 4.6-4.9 at 150-200 (4.1-5.3 ms) and 5.9-6.9 beyond (up to 16-30 ms, against
3.5-10 for the flow), over four runs. Above 200 are 5 % of those LPs and their slowest: the
flow takes them, GLOP every other one (``benchmarks/test_step_cost.py``,
``test_auto_rule_glop_against_flow_by_size``).
On 100 x 100 arenas with N_p = 20, GLOP took 1.7-12 s on LPs of 52,000-94,000 variables that
the flow solved in 0.15-0.35 s. Under the tie rule the optimum is unique, so the choice does
not change the plan; with ``ties="solver"`` or the l1 objective, auto is GLOP."""


def choose_backend(backend: str, problems: list[TypeProblem], unique: bool) -> str:
    """The backend that solves these problems (``auto`` resolved by ``AUTO_FLOW_NODES``)."""
    if backend != "auto":
        return backend
    if unique and sum(int(p.kept[1:].sum()) for p in problems) > AUTO_FLOW_NODES:
        return "flow"
    return "glop"


def solve_step(
    arena: Arena,
    team: Team,
    horizon: int,
    starts_per_type: list[np.ndarray],
    rewards_per_type: list[np.ndarray],
    *,
    backend: str = "auto",
    reduction: str = "bounds",
    ties: str = "perturb",
    l1_targets: list[np.ndarray] | None = None,
) -> Solution:
    """One planning step: reduce each type's problem, solve what the reduction did not prove,
    and report the objective in the thesis's terms (the real rewards, no tie term).

    ``rewards_per_type[j]``: (horizon, sectors), the coefficient of x[t + 1] in the
    inner-product objective (4.16)/(4.22)/(4.27). With ``l1_targets`` the objective is the
    l1 distance (3.47) instead, solved by an LP backend as the thesis states it.
    """
    t0 = time.perf_counter()
    graph = team_graph(arena, team)
    rewards = [np.asarray(r, dtype=np.float64) for r in rewards_per_type]
    tie_scale = 0.0
    if ties == "perturb" and l1_targets is None:
        tie_scale = max((max(float(r.max()), -float(r.min())) for r in rewards if r.size),
                        default=0.0) or 1.0
    problems = [type_problem(graph, horizon, s, r, reduction, tie_scale)
                for s, r in zip(starts_per_type, rewards, strict=True)]
    u0: list = [None] * len(problems)
    levels: list = [None] * len(problems)
    for i, p in enumerate(problems):
        if p.proven:
            u0[i], levels[i] = _proven_plan(p)
    build_s = time.perf_counter() - t0
    solve_s, variables, constraints = 0.0, 0, 0
    open_types = [i for i, p in enumerate(problems) if not p.proven]
    solver_objective, integral, used = None, True, ""
    if open_types:
        part_problems = [problems[i] for i in open_types]
        used = backend = choose_backend(backend, part_problems, bool(tie_scale))
        if backend == "flow":
            part = solve_flow(part_problems)
        else:
            t1 = time.perf_counter()
            lp = build_lp(part_problems)
            if l1_targets is not None:
                lp = add_l1_objective(lp, [l1_targets[i] for i in open_types])
            build_s += time.perf_counter() - t1
            part = LP_SOLVERS[backend](lp, graph.n_arcs)
        for i, u, lv in zip(open_types, part.u0, part.levels, strict=True):
            u0[i], levels[i] = u, lv
        build_s += part.build_s
        solve_s, variables, constraints = part.solve_s, part.variables, part.constraints
        solver_objective, integral = part.objective, part.integral
    if l1_targets is not None and solver_objective is not None:
        objective = solver_objective
    else:
        objective = -sum(float(r[t - 1, s] @ v) for r, (t, s, v) in zip(rewards, levels,
                                                                          strict=True))
    return Solution("optimal", objective, u0, levels, arena.n_sectors, horizon, build_s,
                    solve_s, variables, constraints, len(problems) - len(open_types), integral,
                    used)
