"""The one match loop: stored matches of both engines, and episodes stepped from outside as the
learning environments step them, replay bit-identically (every field but wall times and
software versions).

The stored matches are in ``golden_matches.json`` beside this module; after a change that is
meant to change how matches play, write them anew with
``python -m tests.tournament.play.test_loop --write`` and say why in the commit.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tournament.game.team import Team
from tournament.play.engines import play_match
from tournament.play.strategy import Strategy
from tournament.plugins.manager import shared_arena_registry
from tournament.rl.match import SteppedMatch

GOLDEN = Path(__file__).with_name("golden_matches.json")

LATENCY = "cornell:latency=1,jitter=0.5,drop=0.1"

MATCHES: dict[str, dict[str, Any]] = {
    # the simple engine
    "simple/lp-lp/thesis/0": dict(arena="thesis-300", defender="lp-defense",
                                  attacker="lp-attack", seed=0, max_steps=25),
    "simple/lp-scripted/walls/1": dict(arena="walls-300", defender="lp-defense:horizon=3",
                                       attacker="scripted", seed=1),
    "simple/oracle/thesis/2": dict(arena="thesis-300",
                                   defender="lp-defense:predictor=known-path,oracle=true",
                                   attacker="scripted", seed=2, max_steps=20),
    "simple/greedy-drone/small/3": dict(arena="small", defender="greedy", attacker="drone",
                                        seed=3),
    "simple/assign-walk/dlp/4": dict(arena="dlp-9v4", defender="assign",
                                     attacker="random-walk", seed=4),
    "simple/pursuit-lp/small/5": dict(arena="small", defender="pursuit", attacker="lp-attack",
                                      seed=5),
    "simple/stay-stay/small/6": dict(arena="small", defender="stay", attacker="stay", seed=6,
                                     max_steps=4),
    "simple/process/thesis/7": dict(arena="thesis-300", defender="greedy",
                                    attacker="random-walk", seed=7, isolation="process",
                                    max_steps=15),
    # faults, of either team
    "simple/raiser/thesis/8": dict(arena="thesis-300", defender="test-raiser",
                                   attacker="scripted", seed=8),
    "simple/illegal-attacker/thesis/9": dict(arena="thesis-300", defender="greedy",
                                             attacker="test-answer:case=a jump", seed=9),
    "simple/unreadable-defender/small/10": dict(arena="small",
                                                defender="test-answer:case=a string",
                                                attacker="random-walk", seed=10),
    "simple/timeout/small/11": dict(arena="small", defender="test-dawdler:seconds=0.6",
                                    attacker="drone", seed=11, time_limit=0.15),
    # the Cornell engine
    "cornell/lp-lp/thesis/0": dict(arena="thesis-300", defender="lp-defense",
                                   attacker="lp-attack", seed=0, engine=LATENCY,
                                   max_steps=25),
    "cornell/assign-scripted/walls/1": dict(arena="walls-300", defender="assign",
                                            attacker="scripted", seed=1,
                                            engine="cornell:latency=0.5,bandwidth=1"),
    "cornell/perfect/small/2": dict(arena="small", defender="greedy", attacker="random-walk",
                                    seed=2, engine="cornell"),
    "cornell/lag/small/3": dict(arena="small", defender="lp-defense:lag=orders",
                                attacker="drone", seed=3,
                                engine="cornell:latency=1.5,jitter=0.3,substeps=3"),
    "cornell/raiser/thesis/4": dict(arena="thesis-300", defender="test-raiser",
                                    attacker="scripted", seed=4, engine=LATENCY),
    "cornell/illegal-attacker/small/5": dict(arena="small", defender="stay",
                                             attacker="test-answer:case=too few", seed=5,
                                             engine=LATENCY),
}
"""Matches as ``tournament.play_match`` takes them (``arena`` a registered name)."""

EPISODES: dict[str, dict[str, Any]] = {
    "simple/both-free/thesis/0": dict(arena="thesis-300", engine="simple", seed=0),
    "simple/vs-scripted/small/1": dict(arena="small", engine="simple", seed=1,
                                       opponent="scripted", opponent_team=Team.ATTACKER),
    "simple/vs-lp/thesis/2": dict(arena="thesis-300", engine="simple", seed=2,
                                  opponent="lp-defense", opponent_team=Team.DEFENDER,
                                  max_steps=12),
    "cornell/both-free/small/3": dict(arena="small", engine=LATENCY, seed=3),
    "cornell/vs-assign/thesis/4": dict(arena="thesis-300", engine="cornell:latency=0.5",
                                       seed=4, opponent="assign",
                                       opponent_team=Team.DEFENDER),
}
"""Episodes stepped from outside (``SteppedMatch``), actions drawn from the seed."""


def _timeless(value: Any) -> Any:
    """Figures with every wall time (a key ending in ``_s``) blanked."""
    if isinstance(value, dict):
        return {k: (None if k.endswith("_s") else _timeless(v)) for k, v in value.items()}
    if isinstance(value, list):
        return [_timeless(v) for v in value]
    return value


_FRAME = re.compile(r'^\s*File "[^"]*?([^/"]+)", line \d+, in (.+)$')


def _frames(message: str) -> str:
    """A message whose traceback is told by its frames' files and functions only (line
    numbers and source lines move with every edit)."""
    lines = message.split("\n")
    frames = [f"{m[1]}:{m[2]}" for m in map(_FRAME.match, lines) if m]
    return "\n".join([lines[0], *frames, lines[-1]]) if frames else message


def comparable(data: dict[str, Any]) -> dict[str, Any]:
    """A record's dict without what differs between two plays of one match: wall times
    (their count kept), software versions (their names kept) and a traceback's line
    numbers."""
    out = dict(data)
    if out["message"]:
        out["message"] = _frames(out["message"])
    out["planning_time"] = {t: len(v) for t, v in data["planning_time"].items()}
    out["figures"] = _timeless(data["figures"])
    out["versions"] = sorted(data["versions"])
    out["outcome"] = _timeless(data["outcome"])
    return out


def play_case(name: str) -> dict[str, Any]:
    """One stored match played now, as its comparable dict (JSON round-tripped)."""
    case = dict(MATCHES[name])
    record = play_match(case.pop("arena"), case.pop("defender"), case.pop("attacker"),
                        case.pop("seed"), **case)
    return comparable(json.loads(record.to_json()))


def _digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def step_episode(name: str) -> dict[str, Any]:
    """One episode stepped now: per step, each free team's observation digest, reward, and
    the match's state; the path and events at the end."""
    case = dict(EPISODES[name])
    arena = shared_arena_registry().get(case.pop("arena"))
    seed = case.pop("seed")
    opponent = case.pop("opponent", None)
    if opponent is not None:
        from tournament.plugins.manager import shared_strategy_registry

        opponent = shared_strategy_registry().recipe(opponent, case["opponent_team"])
    match = SteppedMatch(arena, opponent=opponent, **case)
    rng = np.random.default_rng(seed)
    steps = []
    try:
        match.reset(seed)
        while True:
            row: dict[str, Any] = {"step": match.step_count}
            actions = {}
            for team in match.free_teams:
                vectors, masks = match.encoded(team)
                row[team.value] = _digest(vectors, masks)
                actions[team] = rng.integers(0, masks.shape[1], size=masks.shape[0])
            if match.over or match.truncated:
                steps.append(row)
                break
            reward = match.step(actions)
            row["reward"] = {t.value: r for t, r in reward.items()}
            row["done"] = match.attacker_done().tolist()
            steps.append(row)
    finally:
        match.close()
    return {"steps": steps, "path": [list(p) for p in match.path],
            "events": [e.to_dict() for e in match.events],
            "over": match.over, "truncated": match.truncated}


def golden() -> dict[str, Any]:
    """Every stored match and episode, played now."""
    return {"matches": {name: play_case(name) for name in MATCHES},
            "episodes": {name: step_episode(name) for name in EPISODES}}


@pytest.fixture(scope="module")
def stored() -> dict[str, Any]:
    """The stored matches and episodes."""
    return json.loads(GOLDEN.read_text())


@pytest.mark.parametrize("name", list(MATCHES))
def test_a_stored_match_replays_identically(test_plugins, stored, name):
    assert play_case(name) == stored["matches"][name]


@pytest.mark.parametrize("name", list(EPISODES))
def test_a_stored_episode_steps_identically(stored, name):
    assert step_episode(name) == stored["episodes"][name]


def test_the_stored_cases_cover_both_engines_faults_and_both_teams(stored):
    records = stored["matches"].values()
    assert {r["engine"] for r in records} == {"simple", "cornell"}
    faults = {(r["engine"], r["at_fault"], r["status"]) for r in records if r["at_fault"]}
    assert {e for e, _, _ in faults} == {"simple", "cornell"}
    assert {t for _, t, _ in faults} == {"defender", "attacker"}
    assert {s for _, _, s in faults} >= {"strategy_error", "illegal_move", "timeout"}
    assert any(r["oracle"] for r in records)
    assert any(r["extra"].get("options", {}).get("latency") for r in records)
    assert {r["end"] for r in records} >= {"all_inactive", "max_steps"}


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python -m tests.tournament.play.test_loop --write")
    import os

    os.environ.setdefault("TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD", "1")
    os.environ["TOURNAMENT_PLUGINS"] = "tests.plugin_strategies"
    played = golden()
    lines = [f"  {json.dumps(group)}: {{" + ",".join(
        f"\n    {json.dumps(name)}: {json.dumps(value, sort_keys=True)}"
        for name, value in played[group].items()) + "}" for group in played]
    GOLDEN.write_text("{\n" + ",\n".join(lines) + "\n}\n")  # a case a line: diffs read
    print(f"wrote {GOLDEN}")


class Teleport:
    """A third engine in one class: the simple engine's rules, except that a unit may be sent
    to any free sector and lands there at once (what the protocol asks of an engine)."""

    kind = "teleport"

    def __init__(self, arena, begin) -> None:
        from tournament.game.rules import GameState

        self.arena = arena
        self.state = GameState(arena, begin.defenders, begin.attackers)
        self.defender_positions = [self.state.defenders.tolist()]
        self.attacker_positions = [self.state.attackers.tolist()]
        self.orders: dict[Team, list[int]] = {}

    @classmethod
    def start(cls, arena, begin, params, *, keep_trajectories=True):
        return cls(arena, begin)

    step = property(lambda self: self.state.step)
    status = property(lambda self: self.state.status)
    events = property(lambda self: self.state.events)
    over = property(lambda self: self.state.over)

    def observe(self):
        from tournament.play.strategy import observe

        s, on = self.state, np.ones(len(self.state.defenders), dtype=bool)
        return {Team.DEFENDER: observe(s.step, s.defenders, on, s.attackers, s.active,
                                       s.attackers, s.defenders),
                Team.ATTACKER: observe(s.step, s.attackers, s.active, s.defenders, on,
                                       s.defenders, s.attackers)}

    final_view = observe

    def order(self, team, destinations):
        from tournament.game.rules import IllegalMove, validate_orders
        from tournament.play.seats import StrategyFailed

        s = self.state
        own, moving = ((s.defenders, np.ones(len(s.defenders), dtype=bool))
                       if team is Team.DEFENDER else (s.attackers, s.active))
        try:
            self.orders[team] = validate_orders(self.arena, team, own, moving, destinations,
                                                one_move=False)
        except IllegalMove as exc:
            raise StrategyFailed(team, "illegal_move", str(exc)) from None

    def advance(self):
        s = self.state
        s.validate = lambda team, orders: list(orders)  # checked in order(), any distance
        events = s.advance(self.orders[Team.DEFENDER], self.orders[Team.ATTACKER])
        self.defender_positions.append(s.defenders.tolist())
        self.attacker_positions.append(s.attackers.tolist())
        return events

    def record(self):
        return {"engine": self.kind, "steps": self.step,
                "defender_positions": self.defender_positions,
                "attacker_positions": self.attacker_positions,
                "events": list(self.events), "extra": {}}


class Jumper(Strategy):
    """Sends its first active unit straight to the DZ's centre (legal only where units
    teleport)."""

    name = "jumper"

    def step(self, obs):
        out = np.array(obs.own)
        active = np.flatnonzero(obs.own_active)
        if len(active):
            out[active[0]] = self.arena.dz_centre
        return out


def test_a_third_engine_is_one_class(monkeypatch, strategies):
    from tournament.game import engine_options
    from tournament.play import engines
    from tournament.play.loop import play_on

    arena = shared_arena_registry().get("thesis-300")
    record = play_on(Teleport, arena, strategies.create("stay"), Jumper(), 0)
    assert record.engine == "teleport" and record.status == "normal"
    assert record.end == "all_inactive" and record.steps == 3  # one attacker a step
    assert [(e.kind, e.attacker) for e in record.events] == [("infiltration", i)
                                                            for i in range(3)]
    assert len(record.planning_time["attacker"]) == len(record.figures["defender"]) == 3
    # The simple engine refuses the same strategy's first move; the loop says so in the record.
    refused = play_match(arena, "stay", Jumper(), 0)
    assert (refused.status, refused.at_fault, refused.steps) == ("illegal_move", "attacker", 0)

    # Named in the two tables, it is what specs, the face and the environments play.
    monkeypatch.setitem(engines.ENGINES, "teleport", Teleport)
    monkeypatch.setitem(engine_options.ENGINE_OPTIONS, "teleport", None)
    named = play_match(arena, "stay", Jumper(), 0, engine="teleport")
    assert comparable(named.to_dict()) == comparable(record.to_dict())
    match = SteppedMatch(arena, engine="teleport", opponent=strategies.create("stay"),
                         opponent_team=Team.DEFENDER, max_steps=5)
    match.reset(0)
    while not match.truncated:
        assert match.step({Team.ATTACKER: np.zeros(3, dtype=np.int64)}) == {
            Team.DEFENDER: 0.0, Team.ATTACKER: 0.0}
    match.close()
    assert match.step_count == 5 and len(match.path) == 6 and not match.over
