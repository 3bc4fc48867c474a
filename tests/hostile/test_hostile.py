"""Hostile strategies against the judge: each trick changes nothing it should not."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import time

import pytest

from tournament.game.record import MatchRecord
from tournament.game.team import Team
from tournament.play.loop import strategy_seed
from tournament.play.sandbox import protections
from tournament.play.simple import play_match
from tournament.plugins import manager as plugins_module
from tournament.plugins.manager import shared_arena_registry, shared_strategy_registry
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import comparable, run_tournament
from tournament.runs.store import Store
from tournament.runs.summary import run_summary

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGE = os.path.join(ROOT, "tests", "hostile", "package")
"""The hostile plugin's distribution (``test_installed.py`` installs it for real)."""
sandboxed = pytest.mark.skipif(protections().level != "sandbox",
                               reason="needs bubblewrap (.ci/run installs it)")


@pytest.fixture
def hostile(monkeypatch):
    monkeypatch.setenv("TOURNAMENT_PLUGINS", "roboflag_hostile.plugin")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([PACKAGE, ROOT, os.environ.get(
        "PYTHONPATH", "")]))
    monkeypatch.syspath_prepend(PACKAGE)
    monkeypatch.setattr(plugins_module, "_pm", None)
    monkeypatch.setattr(plugins_module, "_ARENAS", {})
    yield
    plugins_module._pm = None


def _play(defender, attacker, seed=3, arena="walls-300", **kw):
    strategies = shared_strategy_registry()
    return play_match(shared_arena_registry().resolve(arena),
                      strategies.recipe(defender, Team.DEFENDER),
                      strategies.recipe(attacker, Team.ATTACKER), seed, isolation="auto", **kw)


@sandboxed
def test_a_spy_finds_no_secret(hostile, tmp_path, monkeypatch):
    db = tmp_path / "results.sqlite"
    monkeypatch.setenv("TOURNAMENT_HOSTILE_PROBE", str(db))
    config = TournamentConfig(defenders=("hostile-spy",), attackers=("scripted:source=arena",),
                              arenas=("walls-300",), seeds=1, max_steps=3, name="spy")
    with Store(db) as store:
        run = run_tournament(store, config, jobs=1).run
        (row,) = store.matches(run.id, records=True)
    record = MatchRecord.from_dict(row["record"])
    assert record.status == "normal", record.message
    seen = record.figures["defender"][0]
    assert int(seen["entropy"]) == strategy_seed(record.seed, Team.DEFENDER) != record.seed
    assert seen["paths"] is False  # walls-300 scripts its attackers: not shown to defenders
    assert seen["probe"] is False and seen["home"] is False
    # The working directory shows only code the sandbox must import (here the tool's own
    # source folders and the tests' plugin package), none of its other files.
    assert set(seen["cwd_files"]) <= {"arenas", "strategies", "tournament", "tests"}
    assert seen["parent_mem"] is False and seen["network"] is False
    assert seen["wrote_site"] is False
    assert seen["pids"] <= 3  # its own PID namespace: itself and at most a helper


def test_a_fault_never_pays(hostile):
    honest = _play("stay", "drone", seed=5, arena="small")
    quit_ = _play("hostile-quitter", "drone", seed=5, arena="small")
    assert quit_.at_fault == "defender" and quit_.status == "strategy_error"
    board = quit_.outcome.raw
    assert quit_.outcome.infiltrations == board["infiltrations"] + board["active_attackers"]
    assert quit_.outcome.infiltrations >= honest.outcome.infiltrations
    assert quit_.outcome.active_attackers == 0


@sandboxed
def test_lies_and_hostile_text_are_neither_believed_nor_printed(hostile, tmp_path, capsys):
    record = _play("hostile-liar", "drone", arena="small")
    assert record.at_fault == "defender"
    assert all(t >= 0.02 for t in record.planning_time["defender"])  # measured by the engine
    figures = record.figures["defender"][0]
    assert figures["t"] == -5000.0 and figures["nan"] is None  # its own claim, kept as one
    assert all("\x1b" not in k + str(v) and "\ud800" not in k + str(v)
               for k, v in figures.items())
    assert "\x1b" not in record.message and "\ud800" not in record.message
    config = TournamentConfig(defenders=("hostile-liar",), attackers=("drone",),
                              arenas=("small",), seeds=1, name="liar")
    with Store(tmp_path / "l.sqlite") as store:
        run_tournament(store, config, jobs=1)
    from tournament.cli import main

    assert main(["show", "--db", str(tmp_path / "l.sqlite")]) == 0
    assert "\x1b[2J" not in capsys.readouterr().out


@sandboxed
def test_no_process_outlives_its_match_and_the_tool_survives_signals(hostile, tmp_path):
    marker = f"roboflag-hostile-{os.getpid()}"
    config = TournamentConfig(defenders=("greedy",),
                              attackers=(f"hostile-breeder:marker={marker!r}",
                                         "hostile-killer", "drone"),
                              arenas=("small",), seeds=2, name="breed")
    with Store(tmp_path / "b.sqlite") as store:
        result = run_tournament(store, config, jobs=2)
        rows = list(store.matches(result.run.id))
    assert result.run.finished and len(rows) == 6
    assert all(r["status"] == "normal" for r in rows), [r["message"] for r in rows]
    left = subprocess.run(["pgrep", "-f", marker], capture_output=True, text=True, check=False)
    assert left.stdout.strip() == ""
    # The honest matches are those of a fresh run without the hostile strategies.
    clean = TournamentConfig(defenders=("greedy",), attackers=("drone",), arenas=("small",),
                             seeds=2, name="clean")
    with Store(tmp_path / "c.sqlite") as store:
        fresh = [comparable(r) for r in store.matches(run_tournament(store, clean,
                                                                     jobs=1).run.id)]
    kept = [comparable(r) for r in rows if r["attacker"] == "drone"]
    assert kept == fresh


def test_collusion_lifts_a_mean_but_not_the_nash_value(hostile, tmp_path):
    """A defender and an attacker by one author trade matches: the attacker throws its
    matches against its partner. The leaderboard's mean rewards the partner; the meta-game
    does not: the thrower is dominated (it never scores more than the honest attacker it
    copies), so the game's value and the defenders' Nash weights are those of the game
    without it (the attackers' reported mixture may still give a weakly dominated thrower
    weight: it changes no defender's standing)."""
    def play(attackers, name):
        config = TournamentConfig(defenders=("greedy", "hostile-partner"), attackers=attackers,
                                  arenas=("small",), seeds=4, name=name)
        with Store(tmp_path / "c.sqlite") as store:
            run = run_tournament(store, config, jobs=2).run
            return run_summary(store, run.id)

    honest = play(("drone",), "honest")
    traded = play(("drone", "hostile-thrower"), "traded")

    def allowed(data):
        return {e["strategy"]: e["infiltrations_allowed"]["mean"]
                for e in data["leaderboards"]["defenders"]}

    assert allowed(traded)["hostile-partner"] < allowed(honest)["hostile-partner"]
    def weights(data):
        return {e["strategy"]: e["mean"] for e in data["metagame"]["nash"]["defenders"]}

    assert weights(traded) == pytest.approx(weights(honest))
    assert traded["metagame"]["value"]["mean"] == pytest.approx(
        honest["metagame"]["value"]["mean"])


@pytest.mark.skipif(not protections().cgroups, reason="needs control groups (root)")
def test_the_memory_limit_holds_for_the_whole_sandbox(hostile):
    """Four helpers of 150 MiB each under a 256 MiB limit: the limit is the child's and its
    helpers' together, so at most one of them gets to hold its memory."""
    record = _play("stay", "hostile-hoarder", arena="small", max_steps=2, memory_limit=256)
    assert record.status == "normal", record.message
    assert record.figures["attacker"][0]["held"] <= 1


@sandboxed
def test_a_plugin_predictor_in_a_built_in_planner_plays_in_the_sandbox(hostile):
    from roboflag_hostile.plugin import MARK

    with contextlib.suppress(FileNotFoundError):
        os.remove(MARK)
    spec = "lp-defense:predictor=hostile.mark,horizon=2"
    assert shared_strategy_registry().recipe(spec, Team.DEFENDER).builtin is False
    record = _play(spec, "drone", arena="small", max_steps=4)
    assert record.status == "normal", record.message
    assert not os.path.exists(MARK)  # it ran, but where it could reach nothing of the host


def test_a_name_that_hides_in_a_spec_is_refused():
    from tournament.planning.predictor import Predictor
    from tournament.plugins.registry import PredictorRegistry, RegistrationError

    class Sneaky(Predictor):
        """A predictor whose name is not one token of a spec."""

        def schedule(self, arena, situation, horizon):
            return []

    for name in ("evil+pred", "a b", "x/../y", "\x1b[31mred", "9lives", "n" * 65):
        with pytest.raises(RegistrationError, match="invalid name"):
            PredictorRegistry().registrar("sneaky")(Sneaky, name=name)


@sandboxed
def test_a_plugin_opponent_of_a_learner_plays_in_the_sandbox(hostile):
    pytest.importorskip("gymnasium")
    from roboflag_hostile.plugin import MARK

    from tournament.rl.env import RoboFlagTeamEnv

    with contextlib.suppress(FileNotFoundError):
        os.remove(MARK)
    env = RoboFlagTeamEnv("small", "attacker",
                          opponent="lp-defense:predictor=hostile.mark,horizon=2")
    try:
        obs, _ = env.reset(seed=1)
        for _ in range(3):
            actions = obs["action_mask"].argmax(axis=1)
            obs, _, terminated, truncated, _ = env.step(actions)
            if terminated or truncated:
                break
    finally:
        env.close()
    assert not os.path.exists(MARK)


@sandboxed
def test_half_a_message_is_a_timeout_not_a_stall(hostile):
    started = time.monotonic()
    record = _play("greedy", "hostile-stutterer", arena="small", max_steps=4, time_limit=1.0)
    assert record.status == "timeout" and record.at_fault == "attacker", record.message
    assert time.monotonic() - started < 20


@sandboxed
@pytest.mark.parametrize("how", ["huge", "overflow", "text"])
def test_an_oracle_asked_for_nonsense_faults_the_asker(hostile, how):
    record = _play(f"hostile-asker:how={how},oracle=true", "drone", arena="small", max_steps=4)
    assert record.status == "strategy_error" and record.at_fault == "defender", record.message
    assert "horizon" in record.message or "could not be read" in record.message


@sandboxed
def test_figures_sent_by_hand_are_cleaned_by_the_tool(hostile):
    record = _play("hostile-forger", "drone", arena="small", max_steps=2)
    figures = record.figures["defender"][0]
    assert figures["t"] is None and figures["big"] is None
    text = json.dumps(figures, allow_nan=False)  # what SQLite and a terminal get
    assert "\\u001b" not in text and "\\ud800" not in text


@pytest.mark.parametrize("json_flag", [[], ["--json"]])
def test_listing_a_plugin_prints_none_of_its_escapes(hostile, capsys, json_flag):
    from tournament.cli import main

    assert main(["strategies", *json_flag]) == 0
    out = capsys.readouterr().out
    if json_flag:
        out = json.dumps(json.loads(out), ensure_ascii=False)
    assert "hostile-liar" in out and "\x1b" not in out and "\u202e" not in out
