"""What a planning step costs beside its solve, and its tail (issue targets):

- thesis-300, N_p 6, 3 v 3, 80 states from real matches: the default step under 2 ms, flow
  under 1 ms, the work outside the solver no larger than the solve;
- 100 x 100, N_p 20, 3 v 3: every state under 2 s with the default backend, median < 0.3 s;
- 100 x 100, N_p 10, 30 v 30: under 100 ms per step;
- with the units' region held fixed, the step's growth exponent against sectors under 0.2.

Each test times its variants interleaved on the same states (these machines are noisy) and
puts the medians in ``extra_info``; ``tournament bench`` writes them up.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from tournament import Observation, Team
from tournament.output.bench import _states, exponent, square_arena
from tournament.plugins.manager import arena_registry, strategy_registry

from .test_planners import observations


@pytest.fixture(scope="module")
def registry():
    return strategy_registry()


def planner(registry, spec, arena, team=Team.DEFENDER):
    strategy = registry.create(spec)
    strategy.start(arena, team, np.random.default_rng(0))
    return strategy


def interleaved(planners: dict, states: list, rounds: int) -> dict[str, dict[str, list]]:
    """Step every planner on every state, ``rounds`` times, interleaved; wall and figures."""
    out = {k: {"wall": [], "solve": [], "proven": []} for k in planners}
    for p in planners.values():
        p.step(states[0])
    for _ in range(rounds):
        for obs in states:
            for key, p in planners.items():
                t0 = time.perf_counter()
                decision = p.step(obs)
                out[key]["wall"].append(time.perf_counter() - t0)
                out[key]["solve"].append(decision.figures.get("solve_s", 0.0))
                out[key]["proven"].append(decision.figures.get("proven", 0))
    return out


def ms(values) -> float:
    return round(1e3 * float(np.median(values)), 3)


@pytest.fixture(scope="module")
def thesis_states(registry):
    thesis = arena_registry().get("thesis-300")
    states = (observations(thesis, registry, Team.DEFENDER, "lp-defense", "scripted", range(6))[:40]
              + observations(thesis, registry, Team.DEFENDER, "lp-defense", "lp-attack",
                             range(3))[:40])
    return thesis, states


def test_thesis_step_beside_its_solve(benchmark, registry, thesis_states):
    """Default (auto: GLOP at this size), glop and flow on 80 real states, interleaved."""
    thesis, states = thesis_states
    specs = {"default": "lp-defense", "glop": "lp-defense:backend=glop",
             "flow": "lp-defense:backend=flow", "thesis ties": "lp-defense:ties=solver"}
    planners = {k: planner(registry, v, thesis) for k, v in specs.items()}
    result = {}
    benchmark.pedantic(lambda: result.update(interleaved(planners, states, 3)), rounds=1,
                       iterations=1)
    for key, r in result.items():
        wall, solve = np.array(r["wall"]), np.array(r["solve"])
        solved = solve > 0
        benchmark.extra_info[f"{key}_step_ms"] = ms(wall)
        benchmark.extra_info[f"{key}_outside_solver_ms"] = ms(wall - solve)
        benchmark.extra_info[f"{key}_solve_ms_when_solved"] = ms(solve[solved]) if solved.any() \
            else 0.0
        benchmark.extra_info[f"{key}_outside_over_solve_total"] = round(
            float((wall - solve).sum() / max(solve.sum(), 1e-12)), 3)
        benchmark.extra_info[f"{key}_proven_share"] = round(float(np.mean(r["proven"])), 3)


def test_grid_100_horizon_20_every_state(benchmark, registry, grid_100):
    """10 states, N_p = 20, 3 v 3: the default backend's slowest and median step."""
    own = np.array(grid_100.defenders.start)
    rng = np.random.default_rng(0)
    states = [Observation(0, own, np.ones(3, bool), e, np.ones(3, bool), e, own)
              for e in (grid_100.attackers.sample(rng) for _ in range(10))]
    planners = {"default": planner(registry, "lp-defense:horizon=20", grid_100),
                "glop": planner(registry, "lp-defense:horizon=20,backend=glop", grid_100)}
    result = {}
    benchmark.pedantic(lambda: result.update(interleaved({"default": planners["default"]},
                                                         states, 2)), rounds=1, iterations=1)
    wall = np.array(result["default"]["wall"])
    benchmark.extra_info["default_median_s"] = round(float(np.median(wall)), 4)
    benchmark.extra_info["default_max_s"] = round(float(wall.max()), 4)
    glop = interleaved({"glop": planners["glop"]}, states, 1)["glop"]["wall"]
    benchmark.extra_info["glop_only_median_s"] = round(float(np.median(glop)), 4)
    benchmark.extra_info["glop_only_max_s"] = round(float(np.max(glop)), 4)


def test_grid_100_thirty_a_side(benchmark, registry):
    """100 x 100, N_p = 10, 30 units a side: one step of the default planner."""
    arena = square_arena(100, units=30)
    states = _states(arena, 3)
    p = planner(registry, "lp-defense:horizon=10", arena)
    result = {}
    benchmark.pedantic(lambda: result.update(interleaved({"default": p}, states, 2)), rounds=1,
                       iterations=1)
    benchmark.extra_info["median_ms"] = ms(result["default"]["wall"])


def test_growth_with_sectors_region_fixed(benchmark, registry):
    """Square arenas of 400 to 10,000 sectors, the attackers 8 moves from the DZ in every
    state: the fitted exponent of the step time against sectors."""
    sides = (20, 30, 50, 70, 100)
    arenas = {side: square_arena(side) for side in sides}
    states = {side: _states(arenas[side], 5) for side in sides}
    planners = {side: planner(registry, "lp-defense", arenas[side]) for side in sides}
    walls: dict[int, list[float]] = {side: [] for side in sides}

    def sweep():
        for _ in range(20):
            for side in sides:
                for obs in states[side]:
                    t0 = time.perf_counter()
                    planners[side].step(obs)
                    walls[side].append(time.perf_counter() - t0)

    benchmark.pedantic(sweep, rounds=1, iterations=1)
    rows = [{"x": side * side, "median_s": float(np.median(walls[side]))} for side in sides]
    benchmark.extra_info["median_ms"] = {side * side: ms(walls[side]) for side in sides}
    benchmark.extra_info["exponent"] = round(exponent(rows), 3)


def test_auto_rule_glop_against_flow_by_size(benchmark, registry, monkeypatch):
    """The LPs the default tournament's LP planners meet (3 seeds of every pairing with
    ``lp-defense`` or ``lp-attack`` on its three arenas), each built and solved by GLOP and by
    the flow: the time ratio by kept sector-stages, behind ``AUTO_FLOW_NODES``."""
    from tournament.planning import lp_backends
    from tournament.planning.lp_model import build_lp, type_problem
    from tournament.play.simple import play_match
    from tournament.runs.config import DEFAULT_ARENAS, DEFAULT_ATTACKERS, DEFAULT_DEFENDERS
    from tournament.strategies import lp

    steps = []
    real = lp.solve_step
    monkeypatch.setattr(lp, "solve_step", lambda *a, **k: steps.append(a) or real(*a, **k))
    arenas = arena_registry()
    pairs = [(d, "lp-attack") for d in DEFAULT_DEFENDERS if d != "lp-defense"] + [
        ("lp-defense", a) for a in DEFAULT_ATTACKERS]
    for name in DEFAULT_ARENAS:
        for seed in range(3):
            for d, a in pairs:
                play_match(arenas.get(name), registry.create(d), registry.create(a), seed)
    monkeypatch.undo()
    problems = []
    for arena, team, horizon, starts, rewards in steps:
        graph = lp.team_graph(arena, team)
        scale = max(max(float(r.max()), -float(r.min())) for r in rewards) or 1.0
        found = [type_problem(graph, horizon, s, np.asarray(r, float), "bounds", scale)
                 for s, r in zip(starts, rewards, strict=True)]
        if open_ := [p for p in found if not p.proven]:
            problems.append((graph, open_, sum(int(p.node[1:].sum()) for p in open_)))
    glop, flow = [], []

    def solve_all():
        for graph, open_, _ in problems:
            t0 = time.perf_counter()
            lp_backends.solve_glop(build_lp(open_), graph.n_arcs)
            t1 = time.perf_counter()
            lp_backends.solve_flow(open_)
            glop.append(t1 - t0)
            flow.append(time.perf_counter() - t1)

    benchmark.pedantic(solve_all, rounds=1, iterations=1)
    nodes = np.array([n for _, _, n in problems])
    g, f = np.array(glop), np.array(flow)
    benchmark.extra_info["lps"] = len(problems)
    for lo, hi in ((0, 50), (50, 100), (100, 150), (150, 200), (200, 300), (300, 10**9)):
        inside = (nodes > lo) & (nodes <= hi)
        if inside.any():
            benchmark.extra_info[f"glop_over_flow_{lo}_{min(hi, 10**4)}"] = round(
                float(np.median(g[inside] / f[inside])), 2)
            benchmark.extra_info[f"glop_ms_{lo}_{min(hi, 10**4)}"] = ms(g[inside])
    auto = np.where(nodes > lp_backends.AUTO_FLOW_NODES, f, g)
    benchmark.extra_info["share_to_flow"] = round(
        float(np.mean(nodes > lp_backends.AUTO_FLOW_NODES)), 3)
    benchmark.extra_info["glop_total_ms"] = round(1e3 * float(g.sum()), 1)
    benchmark.extra_info["auto_total_ms"] = round(1e3 * float(auto.sum()), 1)
    benchmark.extra_info["glop_max_ms"] = round(1e3 * float(g.max()), 2)
    benchmark.extra_info["auto_max_ms"] = round(1e3 * float(auto.max()), 2)


def test_the_step_against_the_whole_lp_in_scipy(benchmark, registry, thesis_states):
    """The planning step against a naive reference, interleaved on 80 real states: the LP
    of (4.16) over the whole arena at every stage (no reduction, no bound), handed to
    scipy's ``linprog`` (HiGHS), as someone would first write it; and GLOP on the same whole
    LP. Under the tie rule every variant's plan is the same: counted, not assumed (goal:
    the default step 100x faster than the reference)."""
    thesis, states = thesis_states
    specs = {"default": "lp-defense", "glop": "lp-defense:backend=glop",
             "flow": "lp-defense:backend=flow",
             "whole LP, glop": "lp-defense:backend=glop,reduction=none",
             "reference": "lp-defense:backend=highs,reduction=none"}
    planners = {k: planner(registry, v, thesis) for k, v in specs.items()}
    walls: dict[str, list[float]] = {k: [] for k in planners}
    same = dict.fromkeys(planners, 0)

    def sweep() -> None:
        keys = list(planners)
        for i, obs in enumerate(states):  # each variant in turn right after the reference
            plans = {}
            for key in keys[i % len(keys):] + keys[:i % len(keys)]:
                p = planners[key]
                t0 = time.perf_counter()
                plans[key] = np.asarray(p.step(obs).destinations).tolist()
                walls[key].append(time.perf_counter() - t0)
            for key in planners:
                same[key] += plans[key] == plans["reference"]

    benchmark.pedantic(sweep, rounds=1, iterations=1)
    reference = float(np.median(walls["reference"]))
    for key, values in walls.items():
        benchmark.extra_info[f"{key}_ms"] = ms(values)
        benchmark.extra_info[f"reference_over_{key}"] = round(reference
                                                              / float(np.median(values)), 1)
    benchmark.extra_info["same_plan_as_reference"] = {k: f"{v} of {len(states)}"
                                                      for k, v in same.items()}
    assert all(v == len(states) for v in same.values())


def _math_opt_model(lp):
    """The reduced LP as a MathOpt model proto, filled from its arrays."""
    from ortools.math_opt import model_pb2

    model = model_pb2.ModelProto()
    n = lp.n_vars
    model.variables.ids.extend(range(n))
    model.variables.lower_bounds.extend(lp.var_lb.tolist())
    model.variables.upper_bounds.extend(lp.var_ub.tolist())
    model.variables.integers.extend([False] * n)
    nz = np.flatnonzero(lp.objective)
    model.objective.linear_coefficients.ids.extend(nz.tolist())
    model.objective.linear_coefficients.values.extend(lp.objective[nz].tolist())
    model.linear_constraints.ids.extend(range(lp.n_rows))
    model.linear_constraints.lower_bounds.extend(lp.row_lb.tolist())
    model.linear_constraints.upper_bounds.extend(lp.row_ub.tolist())
    coo = lp.matrix.tocoo()  # row-major, as the proto requires
    model.linear_constraint_matrix.row_ids.extend(coo.row.tolist())
    model.linear_constraint_matrix.column_ids.extend(coo.col.tolist())
    model.linear_constraint_matrix.coefficients.extend(coo.data.tolist())
    return model


def _math_opt_glop():
    """A function solving a MathOpt model with GLOP under the step's parameters, from a
    starting basis if given: (values, simplex iterations, basis, seconds)."""
    from ortools.math_opt import callback_pb2, model_parameters_pb2, parameters_pb2
    from ortools.math_opt.core.python import solver
    from ortools.math_opt.python import init_arguments

    params = parameters_pb2.SolveParametersProto()
    params.glop.use_dual_simplex = True
    params.glop.use_preprocessing = False
    params.glop.primal_feasibility_tolerance = 1e-10
    params.glop.dual_feasibility_tolerance = 1e-10
    init = init_arguments.StreamableSolverInitArguments().to_proto()
    callbacks = callback_pb2.CallbackRegistrationProto()

    def solve(model, basis=None):
        given = model_parameters_pb2.ModelSolveParametersProto()
        if basis is not None:
            given.initial_basis.CopyFrom(basis)
        t0 = time.perf_counter()
        result = solver.solve(model, parameters_pb2.SOLVER_TYPE_GLOP, init, params, given,
                              None, callbacks, None, None)
        seconds = time.perf_counter() - t0
        (found,) = result.solutions[:1]
        values = np.zeros(len(model.variables.ids))
        values[list(found.primal_solution.variable_values.ids)] = list(
            found.primal_solution.variable_values.values)
        return values, result.solve_stats.simplex_iterations, found.basis, seconds

    return solve


def test_glop_warm_started_at_best(benchmark, registry, thesis_states, monkeypatch):
    """What a basis warm start could save at best, on the 80 real states: each LP the GLOP
    step solves, solved by GLOP through MathOpt (the OR-Tools Python API that takes a
    starting basis) cold and then from its own optimal basis, where no simplex iteration is
    left: no warm start (from the previous step's basis, or a model kept and updated across
    steps) can do better. The step with that solve in place of its own, against the naive
    reference, bounds what the issue's exact means can reach."""
    from tournament.planning import lp_backends

    thesis, states = thesis_states
    glop, reference = (planner(registry, s, thesis) for s in
                       ("lp-defense:backend=glop", "lp-defense:backend=highs,reduction=none"))
    seen: list = []
    real = lp_backends.LP_SOLVERS["glop"]
    monkeypatch.setitem(lp_backends.LP_SOLVERS, "glop",
                        lambda lp, n: seen.append(lp) or real(lp, n))
    solve = _math_opt_glop()
    rows: list[dict] = []

    def sweep() -> None:
        for obs in states:
            t0 = time.perf_counter()
            reference.step(obs)
            ref_wall = time.perf_counter() - t0
            seen.clear()
            t0 = time.perf_counter()
            decision = glop.step(obs)
            row = {"reference": ref_wall, "wall": time.perf_counter() - t0,
                   "solve": decision.figures.get("solve_s", 0.0), "best": None}
            if seen:
                model = _math_opt_model(seen[0])
                cold, iterations, basis, cold_s = solve(model)
                warm, again, _, warm_s = solve(model, basis)
                row.update(best=warm_s, cold=cold_s, iterations=iterations, again=again,
                           same=bool(np.allclose(cold, warm, atol=1e-9)))
            rows.append(row)

    benchmark.pedantic(sweep, rounds=1, iterations=1)
    solved = [r for r in rows if r["best"] is not None]
    best_step = [r["wall"] - r["solve"] + (r["best"] or 0.0) for r in rows]
    ref = float(np.median([r["reference"] for r in rows]))
    info = benchmark.extra_info
    info["solved_steps"] = f"{len(solved)} of {len(rows)}"
    info["step_solve_ms"] = ms([r["solve"] for r in solved])
    info["math_opt_cold_ms"] = ms([r["cold"] for r in solved])
    info["math_opt_from_optimal_basis_ms"] = ms([r["best"] for r in solved])
    info["iterations_cold"] = int(np.median([r["iterations"] for r in solved]))
    info["iterations_from_optimal_basis"] = int(max(r["again"] for r in solved))
    info["step_ms"] = ms([r["wall"] for r in rows])
    info["step_at_best_warm_start_ms"] = ms(best_step)
    info["reference_ms"] = round(1e3 * ref, 3)
    info["reference_over_step"] = round(ref / float(np.median([r["wall"] for r in rows])), 1)
    info["reference_over_step_at_best_warm_start"] = round(ref / float(np.median(best_step)), 1)
    info["target"] = 100
    assert all(r["same"] for r in solved) and info["iterations_from_optimal_basis"] == 0
