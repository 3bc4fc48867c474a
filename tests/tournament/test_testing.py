"""The conformance kit: check_strategy finds, in plain words, what a strategy gets wrong."""

from __future__ import annotations

import os
import random
from typing import Literal

import pytest

from tournament import Decision, Observation, Strategy, Team, TournamentError, candidates
from tournament.testing import check_strategy, parameter_problems, static_problems

FAST = {"arenas": ["small"], "max_steps": 5}


class Holder(Strategy):
    """Defenders hold their start sectors.

    Parameters:
        patience: steps to hold.
        mode: how to hold.
    """

    name = "holder"
    teams = (Team.DEFENDER,)

    def __init__(self, patience: int = 3, mode: Literal["still", "firm"] = "still") -> None:
        self.patience = patience
        self.mode = mode

    def step(self, obs: Observation) -> Decision:
        return Decision(obs.own, {"held": len(obs.own)})


class Careless(Strategy):
    def __init__(self, far=3, how: list | None = None, pace: int = 1.5) -> None:
        pass

    name = "careless"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        return [int(s) + 40 for s in obs.own]


class Drunk(Strategy):
    """Moves at random, from the global random state."""

    name = "drunk"
    teams = (Team.ATTACKER,)

    def step(self, obs: Observation):
        return wander(self.arena, obs, random.choice)


def wander(arena, obs: Observation, pick) -> list[int]:
    """Each active attacker to a sector ``pick`` chooses among its free moves: never one
    another unit stands on or was sent to, so two units never end in one sector."""
    taken = {int(s) for s in obs.own}
    out = []
    for s, on in zip(obs.own, obs.own_active, strict=True):
        here = int(s)
        taken.discard(here)
        free = [int(c) for c in candidates(arena, here, defender=False) if int(c) not in taken]
        out.append(int(pick(free)) if on else here)
        taken.add(out[-1])
    return out


class Unmakeable(Strategy):
    """Cannot be made."""

    name = "unmakeable"
    teams = (Team.DEFENDER,)

    def __init__(self) -> None:
        raise RuntimeError("no")

    def step(self, obs: Observation):
        return obs.own


class Quitter(Strategy):
    """Ends its process."""

    name = "quitter"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        os._exit(3)


class Short(Strategy):
    """Returns one order too few."""

    name = "short"
    teams = (Team.DEFENDER,)

    def step(self, obs: Observation):
        return obs.own[:-1]


def kinds(report) -> list[str]:
    return sorted(p.kind for p in report.problems)


def test_a_conforming_strategy_has_no_problems_and_plays_each_arena():
    report = check_strategy(Holder, **FAST)
    assert report.ok, report.text()
    assert [(p.arena, p.team, p.status) for p in report.played] == [
        ("small", "defender", "normal")]
    assert report.to_dict()["ok"] is True and "no problems" in report.text()


def test_every_shipped_arena_and_every_declared_team_by_default():
    report = check_strategy("stay", max_steps=2)
    assert report.ok, report.text()
    played = {(p.arena, p.team) for p in report.played}
    assert played == {(a, t) for a in ("dlp-9v4", "small", "thesis-300", "walls-300")
                      for t in ("defender", "attacker")}


def test_docstring_and_parameter_faults_are_named():
    text = "\n".join(p.message for p in static_problems(Careless))
    assert "no docstring of its own" in text
    assert "'far' has no type annotation" in text
    assert "'how' is typed" in text and "which a spec cannot give" in text
    assert "'pace' defaults to 1.5, which is not of its type int" in text
    assert "'far' is undocumented" in text
    assert parameter_problems(Holder) == []


def test_a_description_line_that_breaks_off_is_named():
    class RunOn(Holder):
        """Holds its ground, as a defender
        would, on every step."""

    (problem,) = [p for p in static_problems(RunOn) if p.kind == "docstring"]
    assert "RunOn's description line breaks off mid-sentence ('Holds its ground, as a " \
           "defender')" in problem.message
    assert not static_problems(Holder)


def test_an_illegal_move_is_reported_with_the_engines_words():
    report = check_strategy(Careless, **FAST)
    (illegal,) = [p for p in report.problems if p.kind == "illegal_move"]
    assert illegal.arena == "small" and illegal.team == "defender"
    assert "not a move to a neighbouring sector" in illegal.message


def test_missing_moves_are_reported():
    (problem,) = check_strategy(Short, **FAST).problems
    assert problem.kind == "illegal_move" and "expected 2 destinations" in problem.message


def test_global_random_state_is_caught_as_non_determinism():
    report = check_strategy(Drunk, arenas=["small"], max_steps=20)
    assert kinds(report) == ["nondeterministic"]
    assert "self.rng" in report.problems[0].message


@pytest.mark.parametrize(("cls", "kind", "words"), [
    (Unmakeable, "start", "making it raised RuntimeError: no"),
    (Quitter, "crash", "its process ended"),
])
def test_failing_to_start_or_ending_the_process_under_isolation(cls, kind, words):
    (problem,) = check_strategy(cls, **FAST).problems
    assert problem.kind == kind and words in problem.message
    if kind == "start":  # where its constructor raised, as a traceback's last line says it
        assert f'(File "{__file__}", line ' in problem.message
        assert problem.message.endswith(", in __init__)")


def test_a_slow_step_is_reported_against_the_limit():
    class Slow(Holder):
        """Holds, slowly."""

        def step(self, obs: Observation) -> Decision:
            import time

            time.sleep(0.3)  # over half the limit, with room for a loaded machine
            return super().step(obs)

    report = check_strategy(Slow, arenas=["small"], max_steps=1, time_limit=0.5)
    assert "slow" in kinds(report)


def test_bad_input_raises_a_tournament_error():
    with pytest.raises(TournamentError, match="unknown strategy"):
        check_strategy("no-such-strategy")
    with pytest.raises(TournamentError, match="Strategy subclass"):
        check_strategy(object)  # type: ignore[arg-type]


class NumpyDrunk(Drunk):
    """Moves at random, from numpy's global random state."""

    name = "numpy-drunk"

    def step(self, obs: Observation):
        import numpy as np

        return wander(self.arena, obs, np.random.choice)


@pytest.mark.parametrize("isolation", ["none", "auto"])
def test_numpy_global_random_state_is_caught(isolation):
    import numpy as np

    before = np.random.get_state()[1].copy()
    report = check_strategy(NumpyDrunk, arenas=["small"], max_steps=20, isolation=isolation)
    assert kinds(report) == ["nondeterministic"]
    assert (np.random.get_state()[1] == before).all()  # the caller's global state is kept


def test_teams_that_are_not_declared_are_a_problem():
    class Nowhere(Holder):
        """Plays nowhere."""

        teams = ()

    assert "registration" in kinds(check_strategy(Nowhere, **FAST))


def test_a_class_a_plugin_registered_is_checked_by_its_spec(test_plugins):
    from tests.plugin_strategies import Raiser

    report = check_strategy(Raiser, **FAST)
    assert report.strategy == "test-raiser"
    (problem,) = [p for p in report.problems if p.kind == "strategy_error"]
    assert "planned failure" in problem.message


def test_progress_is_told_each_match_before_it_is_played():
    told = []
    check_strategy(Holder, arenas=["small", "thesis-300"], max_steps=3,
                   progress=lambda done, total, doing: told.append((done, total, doing)))
    assert told == [(0, 2, "defender on small"), (1, 2, "defender on thesis-300")]


def test_a_match_that_faulted_is_not_played_a_second_time(monkeypatch):
    import tournament.testing as testing

    plays = []
    real = testing.play

    def counted(*args, **kwargs):
        plays.append(args[0].name)
        return real(*args, **kwargs)

    monkeypatch.setattr(testing, "play", counted)
    assert "illegal_move" in kinds(check_strategy(Careless, **FAST))
    assert plays == ["small"]  # the fault is the answer: nothing to compare a replay with
    plays.clear()
    check_strategy(Holder, **FAST)
    assert plays == ["small", "small"]  # a normal match is played twice
