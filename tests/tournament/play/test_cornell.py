"""The Cornell-like engine: invariants, the lossy network, and equivalence with the simple
engine when the network is perfect."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import make_arena
from tournament import Observation, Strategy, Team
from tournament.errors import ArenaError, SpecError
from tournament.game.arena_file import arena_from_dict
from tournament.game.engine_options import CornellOptions, engine_from_spec
from tournament.game.record import MatchRecord
from tournament.play.cornell import play_cornell
from tournament.play.engines import play
from tournament.play.simple import play_match


def same_play(simple: MatchRecord, cornell: MatchRecord) -> bool:
    def events(r):
        return sorted((e.step, e.kind, e.attacker, e.sector) for e in r.events)

    return (simple.defender_positions == cornell.defender_positions
            and simple.attacker_positions == cornell.attacker_positions
            and events(simple) == events(cornell) and simple.status == cornell.status
            and simple.outcome.infiltrations == cornell.outcome.infiltrations
            and simple.outcome.interceptions == cornell.outcome.interceptions)


@pytest.mark.parametrize(("defender", "attacker"), [
    ("greedy", "scripted"), ("assign", "drone"), ("lp-defense", "random-walk"),
    ("lp-defense", "lp-attack"), ("stay", "scripted"), ("assign", "random-walk")])
def test_a_perfect_network_reproduces_the_simple_engine(arenas, strategies, defender, attacker):
    for name in ("thesis-300", "small", "walls-300"):
        arena = arenas.get(name)
        for seed in range(5):
            simple = play_match(arena, strategies.create(defender), strategies.create(attacker),
                                seed)
            cornell = play_cornell(arena, strategies.create(defender),
                                   strategies.create(attacker), seed)
            assert same_play(simple, cornell), (name, seed)


def trajectories(record, team):
    return np.array(record.extra["trajectories"][team])  # (time, units, 2)


@pytest.mark.parametrize("options", [CornellOptions(), CornellOptions(latency=1.5, drop=0.2),
                                     CornellOptions(latency=0.3, jitter=0.6, bandwidth=1)])
def test_invariants(arenas, strategies, options):
    for name in ("walls-300", "thesis-300"):
        arena = arenas.get(name)
        for seed in range(4):
            record = play_cornell(arena, strategies.create("lp-defense"),
                                  strategies.create("random-walk"), seed, options)
            assert record.status == "normal", record.message
            for team in ("defender", "attacker"):
                path = trajectories(record, team)
                step = np.hypot(*np.diff(path, axis=0).transpose(2, 0, 1))
                # Trajectories are stored to 1e-4 sector widths.
                assert step.max() <= options.speed / options.substeps + 2e-4
                rows, cols = np.rint(path[..., 0]).astype(int), np.rint(path[..., 1]).astype(int)
                inside = np.maximum(np.abs(path[..., 0] - rows), np.abs(path[..., 1] - cols))
                sector = rows * arena.width + cols
                deep = inside < 0.5 - 1e-9
                assert not (arena.obstacle_mask[sector] & deep).any()
                if team == "defender":
                    assert not (arena.dz_mask[sector] & deep).any()


class Sender(Strategy):
    """Orders its only defender one sector east every step, and records what it saw."""

    name = "test-sender"
    teams = (Team.DEFENDER,)

    def start(self, arena, team, rng):
        super().start(arena, team, rng)
        self.seen = []

    def step(self, obs: Observation):
        self.seen.append(int(obs.own[0]))
        return np.array([obs.own[0] + 1])


def corridor():
    return arena_from_dict({
        "width": 14, "height": 3, "max_steps": 8,
        "defense_zone": {"sectors": [[2, 13]]},
        "defenders": {"count": 1, "start": [[0, 0]]},
        "attackers": {"count": 1, "start": [[2, 0]]},
    }, source="corridor", default_name="corridor")


@pytest.mark.parametrize("latency", [0, 1, 2])
def test_latency_shifts_the_reaction_by_that_many_periods(strategies, latency):
    arena = corridor()
    record = play_cornell(arena, Sender(), strategies.create("stay"), 0,
                          CornellOptions(latency=latency))
    cols = trajectories(record, "defender")[:, 0, 1]
    sub = CornellOptions().substeps
    first_move = int(np.argmax(cols > 1e-9))  # substep at which the robot starts to move
    assert first_move == latency * sub + 1


def test_a_dropped_order_leaves_the_robot_on_its_last_order(strategies):
    arena = corridor()
    # With every message after the first few lost, the robot keeps driving to its last order
    # and then stays there.
    record = play_cornell(arena, Sender(), strategies.create("stay"), 3,
                          CornellOptions(drop=0.9))
    counts = record.extra["messages"]["defender"]
    assert counts["orders_dropped"] > 0
    cols = trajectories(record, "defender")[:, 0, 1]
    assert (np.diff(cols) >= -1e-12).all()  # never turned back
    assert cols[-1] <= counts["orders_delivered"] + 1e-9


def test_bandwidth_limits_the_orders_sent(strategies, thesis):
    record = play_cornell(thesis, strategies.create("greedy"), strategies.create("drone"), 0,
                          CornellOptions(bandwidth=1))
    counts = record.extra["messages"]["defender"]
    assert counts["orders_over_bandwidth"] == 2 * record.steps
    assert counts["orders_sent"] == record.steps


def test_more_lag_helps_the_attackers(strategies, thesis):
    def infiltrations(latency):
        return np.mean([play_cornell(thesis, strategies.create("lp-defense"),
                                     strategies.create("scripted"), s,
                                     CornellOptions(latency=latency)).outcome.infiltrations
                        for s in range(8)])

    assert infiltrations(0) < infiltrations(2)


def test_engine_specs_and_arena_files(strategies):
    assert engine_from_spec(None) == ("simple", {})
    kind, params = engine_from_spec("cornell:latency=1,drop=0.1")
    assert kind == "cornell" and params["latency"] == 1.0 and params["drop"] == 0.1
    for spec, message in [("warp", "unknown engine 'warp'"),
                          ("cornell:lag=1", "unknown engine parameter 'lag'"),
                          ("cornel", r"unknown engine 'cornel' \(did you mean cornell\?\)"),
                          ("cornell:latncy=1", r"'latncy' \(did you mean latency\?\)"),
                          ("cornell:drop=2", "drop must be in"),
                          ("cornell:substeps=100000", "substeps must be at most 1000"),
                          ("simple:latency=1", "takes no parameters")]:
        with pytest.raises(SpecError, match=message):
            engine_from_spec(spec)
    for kind, message in [(3, "unknown engine 3"), (["cornell"], r"unknown engine \['cornell'\]")]:
        with pytest.raises(SpecError, match=message):  # a file's table: a kind of any type
            engine_from_spec({"kind": kind})
    arena = make_arena(engine={"kind": "cornell", "latency": 1.0})
    assert arena.engine["kind"] == "cornell" and arena.engine["latency"] == 1.0
    record = play(arena, strategies.create("greedy"), strategies.create("drone"), 0)
    assert record.engine == "cornell"
    again = MatchRecord.from_json(record.to_json())
    assert again == record and again.extra["messages"]
    with pytest.raises(ArenaError, match="engine: unknown engine 'warp'"):
        make_arena(engine={"kind": "warp"})


def test_a_tournament_on_the_cornell_engine(tmp_path):
    from tournament.runs.config import TournamentConfig
    from tournament.runs.runner import run_tournament
    from tournament.runs.store import Store

    config = TournamentConfig(defenders=("greedy",), attackers=("drone",), arenas=("small",),
                              seeds=2, engine={"kind": "cornell", "latency": 1.0}, name="c")
    with Store(tmp_path / "c.sqlite") as store:
        result = run_tournament(store, config, executor="serial")
        rows = list(store.matches(result.run.id, records=True))
    assert result.played == 2 and all(r["record"]["engine"] == "cornell" for r in rows)
