"""The LP planners: every backend finds the same optimum, and the plans mean what they say."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from tournament import Observation, Team
from tournament.errors import SpecError
from tournament.planning.lp_model import team_graph
from tournament.planning.predictor import Situation
from tournament.play.simple import play_match
from tournament.strategies.lp import LPAttack, LPDefense

BACKENDS = ("glop", "highs", "flow", "milp")


def random_state(arena, rng):
    d = rng.choice(np.flatnonzero(arena.defender_mask), arena.defenders.count, replace=False)
    free = np.flatnonzero(arena.free_mask & ~arena.dz_mask & ~np.isin(np.arange(arena.n_sectors),
                                                                       d))
    a = rng.choice(free, arena.attackers.count, replace=False)
    return d, a


def planner_inputs(planner, arena, d, a):
    """The (starts, rewards) a planner's step would solve for, from a state."""
    planner.start(arena, planner.teams[0], np.random.default_rng(0))
    if isinstance(planner, LPDefense):
        pred = planner.predictor.predict(arena, Situation(a, Team.ATTACKER), planner.horizon)
        own = d
        if planner.model == "aggregate":
            rewards = [pred.sum(axis=1)]
        else:
            rewards = [pred[:, j % len(a)] for j in range(len(d))]
    else:
        pred = planner.predictor.predict(arena, Situation(d, Team.DEFENDER, own=a),
                                         planner.horizon)
        w_dz, w_d = planner.weights()
        reward = w_dz[:, None] * arena.dz_mask[None, :] - w_d[:, None] * pred.sum(axis=1)
        own = a
        rewards = [reward] * (1 if planner.model == "aggregate" else len(a))
    starts = [own] if planner.model == "aggregate" else [own[j : j + 1] for j in range(len(own))]
    return starts, rewards


def close(x, y):
    return abs(x - y) <= 1e-6 * max(1.0, abs(x), abs(y)) or abs(x - y) <= 1e-9


SLOW_REFERENCES = ("milp", "highs")
"""The reference backends (SCIP's MILP, scipy's HiGHS), two thirds of this test's time: they
check every other state, the others every state."""


@pytest.mark.parametrize("model", ["aggregate", "per-unit"])
@pytest.mark.parametrize("cls", [LPDefense, LPAttack])
def test_all_backends_find_the_same_optimum(arenas, cls, model):
    rng = np.random.default_rng(zlib.crc32(f"{cls.name}-{model}".encode()))
    checked = 0
    for name in arenas.names():
        arena = arenas.get(name)
        planners = {b: cls(backend=b, model=model) for b in BACKENDS}
        reach = cls(model=model, reduction="reach")
        for i in range(50):
            d, a = random_state(arena, rng)
            starts, rewards = planner_inputs(planners["glop"], arena, d, a)
            values = {}
            for backend, planner in planners.items():
                if backend in SLOW_REFERENCES and i % 2:  # the references on every other state
                    continue
                planner.start(arena, planner.teams[0], np.random.default_rng(0))
                values[backend] = planner.solve(starts, rewards).objective
            if i < 15:  # the bounds reduction against the plain reachability one
                reach.start(arena, reach.teams[0], np.random.default_rng(0))
                values["glop, reach"] = reach.solve(starts, rewards).objective
            ref = values["glop"]
            assert all(close(v, ref) for v in values.values()), (name, i, values)
            checked += 1
    assert checked == 50 * len(arenas.names())


def test_auto_hands_the_large_lps_to_the_flow_and_the_plan_stays(thesis):
    """backend=auto: GLOP up to AUTO_FLOW_NODES kept sector-stages, the flow beyond, with
    GLOP's own plan and optimum either way (the tie rule makes the optimum unique)."""
    from tournament.planning.lp_backends import AUTO_FLOW_NODES

    rng = np.random.default_rng(5)
    auto, glop = LPDefense(), LPDefense(backend="glop")
    used = []
    for _ in range(60):
        d, a = random_state(thesis, rng)
        starts, rewards = planner_inputs(glop, thesis, d, a)
        auto.start(thesis, Team.DEFENDER, np.random.default_rng(0))
        mine, ref = auto.solve(starts, rewards), glop.solve(starts, rewards)
        if mine.proven:
            continue
        assert close(mine.objective, ref.objective)
        for (ma, mv), (ra, rv) in zip(mine.u0, ref.u0, strict=True):
            assert np.array_equal(ma, ra) and np.allclose(mv, rv)
        used.append(mine.backend)
    assert set(used) == {"glop", "flow"}, (AUTO_FLOW_NODES, used)


def test_reductions_do_not_change_the_optimum(thesis):
    rng = np.random.default_rng(7)
    for cls in (LPDefense, LPAttack):
        planners = [cls(reduction=r) for r in ("none", "reach", "bounds")]
        for _ in range(6):
            d, a = random_state(thesis, rng)
            starts, rewards = planner_inputs(planners[0], thesis, d, a)
            values = []
            for p in planners:
                p.start(thesis, p.teams[0], np.random.default_rng(0))
                solution = p.solve(starts, rewards)
                values.append(solution.objective)
            assert close(values[0], values[1]) and close(values[0], values[2]), values


class Still:
    """An oracle: the enemy stands still where it is."""

    def __init__(self, sectors):
        self.sectors = np.asarray(sectors)

    def __call__(self, horizon):
        return np.tile(self.sectors, (horizon, 1))


def obs(own, enemy):
    own, enemy = np.array(own), np.array(enemy)
    return Observation(0, own, np.ones(len(own), bool), enemy, np.ones(len(enemy), bool),
                       enemy, own)


@pytest.mark.parametrize("backend", BACKENDS)
def test_obvious_case_defender_steps_onto_the_still_attacker(thesis, backend):
    defender, attacker = thesis.sector(3, 3), thesis.sector(3, 4)
    planner = LPDefense(predictor="known-path", backend=backend, horizon=4)
    planner.start(thesis, Team.DEFENDER, np.random.default_rng(0))
    planner.enemy_script = Still([attacker])
    decision = planner.step(obs([defender], [attacker]))
    assert decision.destinations.tolist() == [attacker]
    assert decision.figures["objective"] == pytest.approx(-4.0)  # on it at every stage
    assert decision.figures["integral"] and decision.figures["status"] == "optimal"


def test_plans_never_enter_the_dz(thesis):
    rng = np.random.default_rng(3)
    planner = LPDefense()
    planner.start(thesis, Team.DEFENDER, np.random.default_rng(0))
    for _ in range(10):
        d, a = random_state(thesis, rng)
        starts, rewards = planner_inputs(planner, thesis, d, a)
        rewards = [r + thesis.dz_mask[None, :] * 5.0 for r in rewards]  # tempt it
        solution = planner.solve(starts, rewards)
        assert all(x[:, thesis.dz_mask].sum() == 0 for x in solution.x)
        _, dst = team_graph(thesis, Team.DEFENDER).arcs
        assert not thesis.dz_mask[dst].any()


def test_per_unit_lets_defenders_stack_aggregate_never(thesis):
    d = np.array([thesis.sector(4, 5), thesis.sector(4, 7)])
    a = np.array([thesis.sector(1, 6)])
    stacked = {}
    for model in ("aggregate", "per-unit"):
        planner = LPDefense(model=model, predictor="known-path", horizon=5)
        planner.start(thesis, Team.DEFENDER, np.random.default_rng(0))
        reward = np.zeros((5, thesis.n_sectors))
        reward[:, a[0]] = 1.0
        starts = [d] if model == "aggregate" else [d[:1], d[1:]]
        solution = planner.solve(starts, [reward] * len(starts))
        total = np.sum(solution.x, axis=0)
        stacked[model] = total.max()
    assert stacked["aggregate"] <= 1.0 + 1e-9
    assert stacked["per-unit"] >= 2.0 - 1e-9  # both defenders on the attacker's sector


def test_inner_and_l1_objectives_agree_for_integral_predictions(thesis):
    # With a 0/1 prediction e and mass k per stage, |x - e| = x + e - 2 x e, so the l1
    # optimum is k N + sum(e) + 2 * (inner optimum): the thesis's equivalence (3.4.7) holds.
    rng = np.random.default_rng(5)
    for _ in range(5):
        d, a = random_state(thesis, rng)
        script = Still(a)
        values = {}
        for objective in ("inner", "l1"):
            planner = LPDefense(predictor="known-path", objective=objective, horizon=5)
            planner.start(thesis, Team.DEFENDER, np.random.default_rng(0))
            planner.enemy_script = script
            values[objective] = planner.step(obs(d, a)).figures["objective"]
        e_sum = 5 * len(a)
        assert values["l1"] == pytest.approx(len(d) * 5 + e_sum + 2 * values["inner"], abs=1e-6)


def test_attack_stage_weights():
    planner = LPAttack(stage_weights="ends", horizon=6, w_dz=0.01, w_d=0.99)
    w_dz, w_d = planner.weights()
    assert w_dz.tolist() == [0.01, 0, 0, 0, 0, 0.01] and w_d.tolist() == [0.99, 1, 1, 1, 1, 0.99]
    assert LPAttack().weights()[0].tolist() == [0.01] * 6


def test_parameter_errors(strategies):
    for spec, message in [
        ("lp-defense:horizon=0", "horizon must be from 1 to 500"),
        ("lp-defense:objective=l1,backend=flow", "inner objective only"),
        ("lp-defense:objective=l1,w_lz=0.05", "no low-energy-zone term"),
        ("lp-defense:predictor=g-attack", "cannot predict attackers"),
        ("lp-attack:predictor=g-alt", "cannot predict defenders"),
        ("lp-defense:backend=cplex", "must be one of"),
        ("lp-defense:predictor=nope", "unknown predictor"),
        ("lp-defense:w_togo=-1", "w_togo must be a non-negative number"),
        ("lp-defense:objective=l1,w_togo=0.5", "no cost-to-go term"),
        ("lp-attack:w_togo=nan", "w_togo: must be a finite number"),
        ("lp-defense:lag=later", "must be one of"),
    ]:
        with pytest.raises(SpecError, match=message):
            strategies.create(spec)


def test_solver_failure_is_a_recorded_strategy_error(thesis, strategies, monkeypatch):
    monkeypatch.setattr("tournament.planning.lp_backends.GLOP_PARAMETERS", "no_such_parameter: 1")
    record = play_match(thesis, strategies.create("lp-defense"), strategies.create("drone"), 0)
    assert record.status == "strategy_error" and record.at_fault == "defender"
    assert "PlanningError" in record.message and "GLOP" in record.message


@pytest.mark.parametrize("spec", ["lp-defense", "lp-defense:model=per-unit",
                                  "lp-defense:w_a=0.95,w_lz=0.05", "lp-defense:backend=flow",
                                  "lp-defense:predictor=g-combined"])
def test_lp_defense_plays_and_reports_its_steps(thesis, strategies, spec):
    record = play_match(thesis, strategies.create(spec), strategies.create("scripted"), 2)
    assert record.status == "normal", record.message
    assert record.outcome.interceptions >= 1
    for figures in record.figures["defender"]:
        if figures.get("status") == "idle":
            continue
        for key in ("build_s", "solve_s", "variables", "constraints", "objective", "integral",
                    "status", "predict_s"):
            assert key in figures
        assert figures["status"].startswith("optimal")


def test_lp_attack_plays_against_lp_defense(thesis, strategies):
    record = play_match(thesis, strategies.create("lp-defense"),
                        strategies.create("lp-attack:stage_weights=ends"), 4)
    assert record.status == "normal", record.message
    assert all(f["status"] in ("optimal", "idle") or f["status"].startswith("optimal")
               for f in record.figures["attacker"])


def test_tie_rule_gives_identical_matches_on_every_backend(arenas, strategies):
    """Under the default tie rule the optimum is unique, so glop, highs and flow play the very
    same matches (with ties="solver" they do not: the solvers pick different optima)."""
    for name, attacker, seed in (("small", "lp-attack", 0), ("small", "scripted", 1),
                                 ("thesis-300", "lp-attack", 2)):
        arena = arenas.get(name)
        records = {}
        for backend in ("glop", "highs", "flow"):
            defender = strategies.create(f"lp-defense:backend={backend}")
            enemy = strategies.create(f"{attacker}:backend={backend}"
                                      if attacker.startswith("lp") else attacker)
            r = play_match(arena, defender, enemy, seed)
            records[backend] = (r.defender_positions, r.attacker_positions, r.events)
        assert records["highs"] == records["glop"] and records["flow"] == records["glop"], name


@pytest.mark.parametrize("cls", [LPDefense, LPAttack])
def test_proven_plans_are_the_solvers_plans(thesis, cls):
    """Where the bounds reduction proves its greedy plan optimal (no solver call), the plan
    equals what a solver finds on the LP reduced by reachability alone."""
    rng = np.random.default_rng(11)
    bounds, reach = cls(), cls(backend="flow", reduction="reach")
    proven = 0
    for _ in range(40):
        d, a = random_state(thesis, rng)
        starts, rewards = planner_inputs(bounds, thesis, d, a)
        reach.start(thesis, reach.teams[0], np.random.default_rng(0))
        mine, theirs = bounds.solve(starts, rewards), reach.solve(starts, rewards)
        assert close(mine.objective, theirs.objective)
        for (ma, mv), (ta, tv) in zip(mine.u0, theirs.u0, strict=True):
            assert np.array_equal(ma, ta) and np.allclose(mv, tv)
        proven += mine.proven
    assert proven >= 5


def test_attack_cost_to_go_heads_for_the_dz_where_the_thesis_attack_waits(thesis, strategies):
    """Far from the DZ and from every defender, the thesis's attack sees no reward within
    N_p stages; with the cost-to-go each attacker's first move shortens its way to the DZ."""
    d = np.array([thesis.sector(0, 0), thesis.sector(0, 1), thesis.sector(1, 0)])
    a = np.array([thesis.sector(14, 19), thesis.sector(0, 19), thesis.sector(14, 0)])
    obs = Observation(0, a, np.ones(3, bool), d, np.ones(3, bool), d, a)
    togo = thesis.dist_to_dz
    for spec in ("lp-attack:w_togo=0.3", "lp-attack:w_togo=0.3,backend=flow"):
        planner = strategies.create(spec)
        planner.start(thesis, Team.ATTACKER, np.random.default_rng(0))
        moves = np.asarray(planner.step(obs).destinations)
        assert (togo[moves] == togo[a] - 1).all(), spec


STRONG_ATTACK = ('lp-attack:predictor="g-combined:first=g-attack,second=g-velocity",'
                 'w_togo=0.3,horizon=8')
"""The attack the README recommends (cost-to-go, and defenders predicted by the mean of the
attack and velocity feedback matrices)."""


def test_the_recommended_attack_gets_past_defenders_that_stay_where_the_thesiss_does_not(
        arenas, strategies):
    """On small the two defenders stand beside the one-sector DZ: g-attack predicts them onto
    every way in, so the thesis's attack (with or without cost-to-go) never tries; the mean
    with g-velocity sees them stay and goes round them."""
    small = arenas.get("small")
    got = {spec: sum(play_match(small, strategies.create("stay"), strategies.create(spec),
                                seed).outcome.infiltrations for seed in range(3))
           for spec in ("lp-attack", "lp-attack:w_togo=0.3", STRONG_ATTACK)}
    assert got["lp-attack"] == got["lp-attack:w_togo=0.3"] == 0
    assert got[STRONG_ATTACK] >= 3


VELOCITY_ATTACK = ('lp-attack:predictor="g-combined:first=g-attack,second=g-velocity,'
                   'share=0.15",w_togo=0.3,horizon=8')
"""The README's attack that beats the thesis's against every built-in defender: the same,
with the defenders predicted mostly (0.85) by the velocity feedback matrix."""


def test_weighing_velocity_more_gets_past_assign_where_the_even_mean_does_not(
        thesis, strategies):
    """On thesis-300 against assign (400 seeds, README): 1.24 infiltrations per match with
    share=0.15, 0.20 with (4.58)'s even mean, none with the thesis's attack."""
    got = {spec: sum(play_match(thesis, strategies.create("assign"), strategies.create(spec),
                                seed).outcome.infiltrations for seed in range(4))
           for spec in ("lp-attack", STRONG_ATTACK, VELOCITY_ATTACK)}
    assert got[VELOCITY_ATTACK] >= 2
    assert got[VELOCITY_ATTACK] > max(got["lp-attack"], got[STRONG_ATTACK])


def test_defense_cost_to_go_closes_in_on_the_attackers_routes(thesis, strategies):
    from tournament.strategies.lp import attacker_routes

    d = np.array([thesis.sector(0, 0), thesis.sector(14, 0), thesis.sector(0, 19)])
    a = np.array([thesis.sector(14, 19)])
    obs = Observation(0, d, np.ones(3, bool), a, np.ones(1, bool), a, d)
    route = attacker_routes(thesis, a)
    assert a[0] in route and not thesis.dz_mask[route].any()
    near = thesis.distances_from(route, defenders=True).min(axis=0)
    planner = strategies.create("lp-defense:w_togo=0.5")
    planner.start(thesis, Team.DEFENDER, np.random.default_rng(0))
    moves = np.asarray(planner.step(obs).destinations)
    assert (near[moves] < near[d]).all()


def test_with_no_cost_to_go_the_planners_are_the_thesiss(thesis, strategies):
    for team, default, zero in ((Team.DEFENDER, "lp-defense", "lp-defense:w_togo=0"),
                                (Team.ATTACKER, "lp-attack", "lp-attack:w_togo=0.0")):
        enemy = "scripted" if team is Team.DEFENDER else "assign"
        records = []
        for spec in (default, zero):
            pair = (spec, enemy) if team is Team.DEFENDER else (enemy, spec)
            records.append(play_match(thesis, strategies.create(pair[0]),
                                      strategies.create(pair[1]), 3))
        assert records[0].defender_positions == records[1].defender_positions
        assert records[0].attacker_positions == records[1].attacker_positions


def test_lag_compensation_changes_nothing_where_nothing_lags(thesis, strategies):
    for spec, other, team in (("lp-defense", "scripted", Team.DEFENDER),
                              ("lp-attack", "assign", Team.ATTACKER)):
        records = []
        for lag in ("none", "orders"):
            mine = strategies.create(f"{spec}:lag={lag}")
            pair = (mine, strategies.create(other))
            if team is Team.ATTACKER:
                pair = pair[::-1]
            records.append(play_match(thesis, *pair, 6))
        assert records[0].defender_positions == records[1].defender_positions
        assert records[0].attacker_positions == records[1].attacker_positions


def test_lag_compensation_plans_from_the_orders_in_flight(thesis, strategies):
    planner = strategies.create("lp-defense:lag=orders")
    planner.start(thesis, Team.DEFENDER, np.random.default_rng(0))
    older = np.array([thesis.sector(2, 2), thesis.sector(8, 8), thesis.sector(12, 3)])
    last = np.array([thesis.sector(2, 3), thesis.sector(9, 9), thesis.sector(12, 4)])
    planner.remember(older)
    planner.remember(last)
    seen = older.copy()
    seen[2] = thesis.sector(5, 3)  # far from its last order: that order was lost
    a = np.array([thesis.sector(0, 19)])
    obs = Observation(3, seen, np.ones(3, bool), a, np.ones(1, bool), a, seen)
    own, lead = planner.own_positions(obs)
    assert own.tolist() == [last[0], last[1], seen[2]]
    assert lead == 0  # not every unit is where an order put it: no lag measured
    obs = Observation(3, older, np.ones(3, bool), a, np.ones(1, bool), a, older)
    planner.start(thesis, Team.DEFENDER, np.random.default_rng(0))  # a new match
    planner.remember(older)
    planner.remember(last)
    own, lead = planner.own_positions(obs)
    assert own.tolist() == last.tolist() and lead == 3  # one order late: 3 stages ahead
    dest = np.asarray(planner.step(obs).destinations)
    assert ((dest == last) | thesis.is_step(last, dest)).all()  # moves from the orders' ends
    thesis_planner = strategies.create("lp-defense")
    thesis_planner.start(thesis, Team.DEFENDER, np.random.default_rng(0))
    own, lead = thesis_planner.own_positions(obs)
    assert own.tolist() == older.tolist() and lead == 0


def test_on_the_cornell_engine_lag_compensation_intercepts_more(thesis, strategies):
    from tournament.game.engine_options import CornellOptions
    from tournament.play.cornell import play_cornell

    options = CornellOptions(latency=0.5)
    counts = {}
    for lag in ("none", "orders"):
        counts[lag] = sum(
            sum(e.kind == "interception" for e in play_cornell(
                thesis, strategies.create(f"lp-defense:lag={lag}"), strategies.create("scripted"),
                seed, options, time_limit=None, keep_trajectories=False).events)
            for seed in range(8))
    assert counts["orders"] > counts["none"], counts
