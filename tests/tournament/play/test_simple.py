"""The simple engine: determinism, end conditions, and failing strategies recorded, not raised."""

from __future__ import annotations

import contextlib
import random
import time

import numpy as np
import pytest

from tests.conftest import make_arena
from tournament import Decision, Observation, Strategy, Team
from tournament.game.record import MatchRecord
from tournament.play.seats import Recipe
from tournament.play.simple import play_match


class Raiser(Strategy):
    """Raises on its third step."""

    name = "raiser"

    def step(self, obs: Observation):
        if obs.step == 2:
            raise RuntimeError("boom")
        return obs.own


class RaisesAtStart(Strategy):
    """Raises in start()."""

    name = "raises-at-start"

    def start(self, arena, team, rng):
        raise ValueError("cannot start")


class Sleeper(Strategy):
    """Sleeps on every step, swallowing every Exception."""

    name = "sleeper"

    def __init__(self, seconds: float = 5.0) -> None:
        self.seconds = seconds

    def step(self, obs: Observation):
        # A careless strategy that swallows every Exception must still be stopped.
        with contextlib.suppress(Exception):
            time.sleep(self.seconds)
        return obs.own


class Jumper(Strategy):
    """Teleports its first unit five sectors away."""

    name = "jumper"

    def step(self, obs: Observation):
        out = obs.own.copy()
        out[0] = (out[0] + 5) % 49
        return out


class Reporter(Strategy):
    """Stays, and reports figures in numpy types."""

    name = "reporter"

    def step(self, obs: Observation):
        return Decision(obs.own, {"n": np.int64(obs.step), "vec": np.arange(2), "x": 0.5})


class GlobalRandom(Strategy):
    """Misbehaves by drawing from the global random state; uses its own rng for moves."""

    name = "global-random"

    def step(self, obs: Observation):
        random.random()
        np.random.random()
        return obs.own


def comparable(record: MatchRecord) -> dict:
    data = record.to_dict()
    for key in ("planning_time", "versions"):
        data.pop(key)
    data["outcome"].pop("planning_mean_s")
    data["outcome"].pop("planning_max_s")
    return data


def test_same_seed_same_match(strategies, thesis):
    for attacker in ("scripted", "random-walk", "drone"):
        runs = [play_match(thesis, strategies.create("greedy"), strategies.create(attacker), 11)
                for _ in range(2)]
        assert comparable(runs[0]) == comparable(runs[1])


def test_different_seeds_differ(strategies, thesis):
    a = play_match(thesis, strategies.create("stay"), strategies.create("random-walk"), 1)
    b = play_match(thesis, strategies.create("stay"), strategies.create("random-walk"), 2)
    assert a.attacker_positions != b.attacker_positions


def test_global_random_state_does_not_matter(strategies, thesis):
    random.seed(1)
    np.random.seed(1)
    a = play_match(thesis, strategies.create("assign"), strategies.create("random-walk"), 4)
    random.seed(2)
    np.random.seed(2)
    b = play_match(thesis, strategies.create("assign"), strategies.create("random-walk"), 4)
    assert comparable(a) == comparable(b)


def test_ends_when_no_attacker_is_active(strategies, thesis):
    record = play_match(thesis, strategies.create("stay"), strategies.create("drone"), 0)
    out = record.outcome
    assert record.status == "normal" and record.end == "all_inactive"
    assert out.active_attackers == 0 and out.infiltrations + out.interceptions == 3
    assert record.steps < thesis.max_steps


def test_ends_after_max_steps(strategies):
    arena = make_arena(max_steps=5)
    record = play_match(arena, strategies.create("stay"), strategies.create("stay"), 0)
    assert record.status == "normal" and record.end == "max_steps" and record.steps == 5
    assert record.outcome.active_attackers == 1
    assert len(record.defender_positions) == len(record.attacker_positions) == 6


def test_record_holds_positions_times_and_figures(strategies, thesis):
    record = play_match(thesis, Reporter(), strategies.create("drone"), 3)
    assert len(record.defender_positions) == record.steps + 1
    assert len(record.planning_time["defender"]) == record.steps
    assert all(t >= 0 for t in record.planning_time["attacker"])
    assert record.figures["defender"][1] == {"n": 1, "vec": [0, 1], "x": 0.5}
    assert record.figures["attacker"][0] == {}
    assert record.defender == "reporter" and record.attacker == "drone"


def test_json_round_trip_is_lossless(strategies, thesis):
    record = play_match(thesis, strategies.create("greedy"), strategies.create("scripted"), 9)
    again = MatchRecord.from_json(record.to_json())
    assert again == record
    assert again.to_json() == record.to_json()


def test_raising_strategy_is_recorded(strategies, thesis):
    record = play_match(thesis, Raiser(), strategies.create("scripted:source=generated"), 0)
    assert record.status == "strategy_error" and record.at_fault == "defender"
    assert "RuntimeError: boom" in record.message
    assert record.steps == 2


def test_raising_in_start_is_recorded(strategies, thesis):
    record = play_match(thesis, strategies.create("stay"), RaisesAtStart(), 0)
    assert record.status == "strategy_error" and record.at_fault == "attacker"
    assert "cannot start" in record.message and record.steps == 0


def test_illegal_move_is_recorded(strategies, thesis):
    record = play_match(thesis, strategies.create("stay"), Jumper(), 0)
    assert record.status == "illegal_move" and record.at_fault == "attacker"
    assert "not a move to a neighbouring sector" in record.message


def test_too_slow_strategy_is_stopped_and_recorded(strategies, thesis):
    t0 = time.perf_counter()
    record = play_match(thesis, Sleeper(seconds=5.0), strategies.create("drone"), 0,
                        time_limit=0.2)
    assert time.perf_counter() - t0 < 2.0  # interrupted, not waited out
    assert record.status == "timeout" and record.at_fault == "defender"
    assert "time limit of 0.2 s" in record.message


def test_bad_seed_is_refused(strategies, thesis):
    with pytest.raises(ValueError, match="seed"):
        play_match(thesis, strategies.create("stay"), strategies.create("drone"), -1)


def test_global_random_use_does_not_break_determinism(strategies, thesis):
    a = play_match(thesis, GlobalRandom(), strategies.create("random-walk"), 5)
    b = play_match(thesis, GlobalRandom(), strategies.create("random-walk"), 5)
    assert comparable(a) == comparable(b)


def test_strategy_sees_read_only_arrays_and_previous_positions(strategies, thesis):
    seen = []

    class Spy(Strategy):
        name = "spy"

        def step(self, obs):
            seen.append(obs)
            with pytest.raises(ValueError):
                obs.own[0] = 0
            return obs.own

    play_match(thesis, Spy(), strategies.create("drone"), 0, max_steps=3)
    assert seen[0].step == 0 and (seen[0].enemy_prev == seen[0].enemy).all()
    assert (seen[1].enemy_prev == seen[0].enemy).all()
    assert seen[0].own_active.all() and len(seen[0].enemy_active) == 3
    assert Team.DEFENDER.enemy is Team.ATTACKER


@pytest.mark.parametrize("isolation", ["none", "process"])
def test_enemy_script_only_by_grant_and_then_the_true_future(strategies, arenas, isolation):
    arena = arenas.get("walls-300")
    seen = {}

    class Peeker(Strategy):
        name = "peeker"

        def step(self, obs):
            seen[obs.step] = self.enemy_script(3)
            if isolation == "process":  # the child's dict is not the test's: report back
                return Decision(obs.own, {"script": seen[obs.step]})
            return obs.own

    granted = Recipe("peeker:oracle=true", Peeker, oracle=True)
    record = play_match(arena, granted, strategies.create("scripted"), 0, isolation=isolation)
    assert record.status == "normal" and record.oracle == ["defender"]
    positions = np.array(record.attacker_positions)
    scripts = ([f["script"] for f in record.figures["defender"]] if isolation == "process"
               else [seen[k] for k in sorted(seen)])
    assert len(scripts) == record.steps
    for step, script in enumerate(scripts):
        ahead = positions[step + 1 : step + 4]
        assert (np.array(script)[: len(ahead)] == ahead).all()
    seen.clear()
    # Without the grant no API gives the enemy's future.
    plain = play_match(arena, Recipe("peeker", Peeker), strategies.create("scripted"), 0,
                       max_steps=2, isolation=isolation)
    assert plain.status == "normal" and plain.oracle == []
    if isolation == "none":
        assert seen[0] is None
    else:
        assert record.figures["defender"][0]["script"] is not None
        assert plain.figures["defender"][0]["script"] is None
    other = play_match(arena, granted, strategies.create("random-walk"), 0, max_steps=2,
                       isolation=isolation)
    assert other.status == "normal"
