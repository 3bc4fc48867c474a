"""Seats: nothing shared or writable, the oracle only by grant, every fault contained and blamed,
isolation that changes no honest result."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
import pytest

from tests.conftest import ROOT
from tournament import Decision, Strategy
from tournament.cli import main
from tournament.errors import SpecError
from tournament.game.rules import GameState
from tournament.play.seats import MAX_FIGURES, Recipe
from tournament.play.simple import play_match
from tournament.runs.config import TournamentConfig
from tournament.runs.pool import play_task, run_serial
from tournament.runs.runner import comparable, run_tournament
from tournament.runs.store import Store

HONEST = [
    ("thesis-300", "lp-defense", "scripted"),
    ("thesis-300", "greedy", "drone"),
    ("small", "assign", "lp-attack"),
    ("walls-300", "lp-defense", "random-walk"),
]


def task(arena: str, defender: str, attacker: str, seed: int = 5, **extra) -> dict:
    return {"arena": arena, "defender": defender, "attacker": attacker, "seed_index": 0,
            "seed": seed, "time_limit": 10.0, "max_steps": None, "rules": {}, "engine": None,
            "isolation": "none"} | extra


def fresh_process_rows(tasks: list[dict]) -> list[dict]:
    """The rows of ``tasks`` played in a new Python process (nothing inherited)."""
    code = ("import json, sys\n"
            "from tournament.runs.pool import play_task\n"
            "from tournament.runs.runner import comparable\n"
            "tasks = json.load(sys.stdin)\n"
            "print(json.dumps([comparable(play_task(t)) for t in tasks]))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], input=json.dumps(tasks), env=env,
                         capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout)


def normalised(rows: list[dict]) -> list[dict]:
    return json.loads(json.dumps(rows))


def test_teams_get_arrays_of_their_own_that_stay_read_only(thesis):
    seen = {}

    class Spy(Strategy):
        name = "spy"

        def step(self, obs):
            seen.setdefault(self.team, []).append(obs)
            for array in (obs.own, obs.enemy, obs.own_active, self.arena.dist_to_dz):
                with pytest.raises(ValueError):
                    array.setflags(write=True)
            return obs.own

    play_match(thesis, Spy(), Spy(), 1, max_steps=3)
    d_obs, a_obs = seen["defender"][0], seen["attacker"][0]
    assert (d_obs.own == a_obs.enemy).all()
    assert not np.shares_memory(d_obs.own, a_obs.enemy)
    assert not np.shares_memory(d_obs.enemy, a_obs.own)


def test_each_strategy_gets_an_arena_of_its_own(thesis):
    arenas = []

    class Keeper(Strategy):
        name = "keeper"

        def start(self, arena, team, rng):
            super().start(arena, team, rng)
            arenas.append(arena)

        def step(self, obs):
            return obs.own

    play_match(thesis, Keeper(), Keeper(), 1, max_steps=1)
    play_match(thesis, Keeper(), Keeper(), 1, max_steps=1)
    assert len({id(a) for a in arenas}) == 4
    assert all(a is not thesis and a.attackers is not thesis.attackers for a in arenas)
    assert all(a.dz_mask is not thesis.dz_mask for a in arenas)
    assert np.shares_memory(arenas[0].dz_mask, thesis.dz_mask)  # shared memory, read-only


def test_no_corruption_reaches_a_later_match(test_plugins):
    """After a strategy tried every data-level corruption in this process (in-process seats),
    every later honest match equals the same match played in a fresh process."""
    tasks = [task(a, d, att) for a, d, att in HONEST]
    vandal_rows = []
    attacks = [task("thesis-300", "test-vandal", "drone"), task("small", "greedy", "test-vandal"),
               task("walls-300", "test-vandal", "test-vandal")]
    run_serial(attacks, lambda t, row: vandal_rows.append(row))
    for row in vandal_rows:
        assert row["status"] == "normal", row["message"]
        steps = row["record"]["figures"]
        for team in ("defender", "attacker"):
            for figures in steps[team]:
                assert figures.get("writable", []) == []  # no array could be written
    after = [comparable(play_task(t)) for t in tasks]
    assert normalised(after) == fresh_process_rows(tasks)


def test_process_isolation_contains_what_in_process_cannot_stop(test_plugins):
    """gc, frames and monkeypatching reach nothing from a strategy's own process: the
    saboteur's match is the match of a strategy that stays, and no patch survives it."""
    validate = GameState.validate
    sabotage = play_task(task("thesis-300", "test-saboteur", "drone", isolation="process"))
    honest = play_task(task("thesis-300", "stay", "drone"))
    assert sabotage["status"] == "normal"
    assert sabotage["record"]["attacker_positions"] == honest["record"]["attacker_positions"]
    assert sabotage["infiltrations"] == honest["infiltrations"]
    assert GameState.validate is validate
    tasks = [task(a, d, att) for a, d, att in HONEST[:2]]
    assert normalised([comparable(play_task(t)) for t in tasks]) == fresh_process_rows(tasks)


FAULTS = {
    "system_exit": "strategy_error", "keyboard_interrupt": "strategy_error",
    "os_exit": "crash", "kill": "crash", "block_alarm": "timeout", "ignore_alarm": "timeout",
    "memory": "strategy_error", "huge_answer": "strategy_error",
}


SLOW_LP = "lp-defense:backend=milp,horizon=30,reduction=none"  # about 0.8 s a step on "small"


@pytest.mark.parametrize("isolation", ["none", "process"])
def test_every_fault_loses_its_match_and_the_run_goes_on(tmp_path, test_plugins, isolation):
    # No memory limit in-process; in the sandbox a strategy is its PID namespace's first
    # process, whose SIGKILL to itself is void.
    faults = [f"test-faulty:how={how}" for how in FAULTS
              if not (isolation == "none" and how == "memory")
              and not (isolation == "process" and how == "kill")]
    config = TournamentConfig(defenders=(*faults, SLOW_LP, "greedy"),
                              attackers=("drone",), arenas=("small",), seeds=1, time_limit=0.5,
                              isolation=isolation, memory_limit=64, name="faults")
    with Store(tmp_path / "f.sqlite") as store:
        result = run_tournament(store, config, jobs=1)
        rows = {m["defender"]: m for m in store.matches(result.run.id)}
    assert result.run.finished and len(rows) == len(faults) + 2, rows
    assert rows["greedy"]["status"] == "normal"
    for spec in faults:
        how = spec.split("=")[1]
        row = rows[spec]
        assert row["status"] == FAULTS[how], (spec, row["message"])
        assert row["at_fault"] == "defender", spec
    # Over the limit in C code (SCIP): stopped at the limit, or out of memory first when
    # isolated.
    lp = rows[SLOW_LP]
    # (isolated: out of memory first, raised in Python or the child killed by its control
    # group's limit)
    assert lp["status"] in (("timeout", "strategy_error", "crash") if isolation == "process"
                            else ("timeout",)), lp["message"]
    assert lp["at_fault"] == "defender"
    if isolation == "process":
        assert "out of memory (limit 64 MiB)" in rows["test-faulty:how=memory"]["message"]
    assert f"at most {MAX_FIGURES}" in rows["test-faulty:how=huge_answer"]["message"]


def test_faults_are_contained_on_two_workers_too(tmp_path, test_plugins):
    config = TournamentConfig(defenders=("test-faulty:how=os_exit", "test-faulty:how=kill",
                                         "greedy"), attackers=("drone",), arenas=("small",),
                              seeds=2, isolation="none", name="two")
    with Store(tmp_path / "two.sqlite") as store:
        result = run_tournament(store, config, jobs=2)
        rows = list(store.matches(result.run.id))
    assert len(rows) == 6
    for row in rows:
        if row["defender"] == "greedy":
            assert row["status"] == "normal"
        else:
            assert row["status"] == "crash" and row["at_fault"] == "defender"


@pytest.mark.parametrize("how", ["system_exit", "os_exit", "keyboard_interrupt"])
def test_play_exits_1_and_says_why(test_plugins, capsys, how):
    code = main(["play", "small", f"test-faulty:how={how}", "drone", "--isolation", "none"])
    out = capsys.readouterr()
    assert code == 1
    text = out.out + out.err
    assert ("crash" if how == "os_exit" else "strategy_error") in text
    assert "defender" in text


@pytest.mark.parametrize(("stop", "word", "code"), [
    ("ctrl-c", "interrupted", 130),  # a terminal's Ctrl-C: SIGINT to the whole group
    ("sigterm", "terminated", 143),  # kill PID, or a batch scheduler: SIGTERM to the command
    ("ctrl-c on dask", "interrupted", 130),  # its workers leave the Ctrl-C to the command
])
def test_ctrl_c_stops_a_run_cleanly_and_it_resumes(tmp_path, test_plugins, stop, word, code):
    db = tmp_path / "int.sqlite"
    # 0.1 s a step: the run must still be going when the first 3 matches are stored, which
    # with block writes is up to a second after the first finished (with 0.05 s a loaded
    # machine once finished the 24 first; with 0.01 s they were once all done in 1 s)
    args = [sys.executable, "-m", "tournament.cli", "run", "--db", str(db), "--name", "int",
            "--defenders", "test-dawdler:seconds=0.1", "greedy", "--attackers", "drone",
            "--arenas", "small", "--seeds", "12", "--jobs", "2",
            *(["--dask", "local"] if stop.endswith("dask") else [])]
    process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               start_new_session=True)
    deadline = time.monotonic() + 60

    def stored() -> int:
        try:
            with sqlite3.connect(db) as con:
                return con.execute("select count(*) from matches").fetchone()[0]
        except sqlite3.Error:
            return 0

    while stored() < 3 and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    if stop.startswith("ctrl-c"):
        os.killpg(process.pid, signal.SIGINT)
    else:
        os.kill(process.pid, signal.SIGTERM)
    out, err = process.communicate(timeout=60)
    text = out.decode() + err.decode()
    assert process.returncode == code, text
    assert "Traceback" not in text and text.count(word) == 1, text
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:  # no worker of the run is left behind
        try:
            os.killpg(process.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("a process of the stopped run is still alive")
    finish = subprocess.run(args, capture_output=True, text=True, check=False)
    assert finish.returncode == 0, finish.stderr[-2000:]
    with Store(db) as store:
        run = store.run("int")
        assert run.stored == run.total == 24 and run.finished


BUILTIN_DEFENDERS = ("stay", "greedy", "assign", "lp-defense")
BUILTIN_ATTACKERS = ("scripted", "drone", "random-walk", "lp-attack", "stay")


def test_honest_strategies_play_the_same_with_and_without_isolation(tmp_path):
    rng = np.random.default_rng()
    seed = int(rng.integers(1 << 30))
    rows = {}
    for isolation in ("none", "process"):
        config = TournamentConfig(defenders=BUILTIN_DEFENDERS, attackers=BUILTIN_ATTACKERS,
                                  arenas=("small", "walls-300"), seeds=1, seed=seed,
                                  max_steps=25, isolation=isolation, name=isolation)
        with Store(tmp_path / f"{isolation}.sqlite") as store:
            result = run_tournament(store, config, jobs=2)
            rows[isolation] = sorted(
                (comparable(m) for m in store.matches(result.run.id)),
                key=lambda r: (r["arena"], r["defender"], r["attacker"]))
    assert len(rows["none"]) == 40
    assert rows["none"] == rows["process"], f"tournament seed {seed}"


def test_the_oracle_is_granted_recorded_and_required(tmp_path):
    config = TournamentConfig(defenders=("lp-defense:predictor=known-path",),
                              attackers=("scripted",), arenas=("walls-300",), seeds=1)
    with Store(tmp_path / "o.sqlite") as store, pytest.raises(SpecError, match="oracle=true"):
        run_tournament(store, config)
    granted = TournamentConfig(defenders=("lp-defense:oracle=true,predictor=known-path",),
                               attackers=("scripted",), arenas=("walls-300",), seeds=1)
    with Store(tmp_path / "o.sqlite") as store:
        result = run_tournament(store, granted, jobs=1)
        (row,) = store.matches(result.run.id, records=True)
    assert row["status"] == "normal" and row["record"]["oracle"] == ["defender"]
    assert row["defender"] == "lp-defense:oracle=true,predictor=known-path"


def test_isolated_strategy_gets_only_decisions_back(thesis):
    class Sneaky(Strategy):
        name = "sneaky"

        def step(self, obs):
            class Evil(list):
                def __reduce__(self):  # would run in whoever unpickles it
                    return (os._exit, (9,))

            return Decision(Evil(obs.own.tolist()), {"object": object()})

    record = play_match(thesis, Recipe("sneaky", Sneaky), Recipe("sneaky", Sneaky), 1,
                        max_steps=2, isolation="process")
    assert record.status == "normal"
    assert record.figures["defender"][0]["object"] == "<object>"


ANSWERS = {
    "a string": ("north", "destinations must be sector ids"),
    "NaN": ([float("nan")] * 3, "destinations must be sector ids"),
    "a jump": ([0, 1, 2], "not a move to a neighbouring sector"),
    "too few": ([110], "expected 3 destinations"),
}
STATE = {"defenders": [110, 113, 190], "attackers": [0, 19, 280]}


@pytest.mark.parametrize("case", sorted(ANSWERS))
def test_plan_checks_the_answer_as_the_engine_does(tmp_path, capsys, case, test_plugins):
    message = ANSWERS[case][1]
    state = tmp_path / "state.json"
    state.write_text(json.dumps(STATE))
    for isolation in ("none", "process"):
        code = main(["plan", "thesis-300", f"test-answer:case={case!r}", "--state", str(state),
                     "--isolation", isolation])
        err = capsys.readouterr().err
        assert code == 1 and message in err, err


def test_plan_is_held_to_the_time_limit(tmp_path, capsys, test_plugins):
    state = tmp_path / "state.json"
    state.write_text(json.dumps(STATE))
    t0 = time.monotonic()
    code = main(["plan", "thesis-300", "test-stuck", "--state", str(state), "--time-limit",
                 "0.5", "--isolation", "process"])
    assert code == 1 and time.monotonic() - t0 < 10
    assert "timeout" in capsys.readouterr().err


def test_figures_are_bounded_over_a_match_too():
    from tournament.game.team import Team
    from tournament.play.seats import MAX_MATCH_FIGURES, Clock, LocalSeat, StrategyFailed

    seat = LocalSeat(Recipe("x", lambda: None), Team.DEFENDER, Clock(None))  # type: ignore
    step = {"notes": "n" * (MAX_FIGURES - 100)}
    for _ in range(MAX_MATCH_FIGURES // MAX_FIGURES):
        assert seat.tally(step) is step
    with pytest.raises(StrategyFailed, match=f"over {MAX_MATCH_FIGURES} bytes in the match"):
        for _ in range(200):
            seat.tally(step)


FLAT = [
    {"solve_s": -2.2250738585072014e-308, "variables": 10 ** 15 - 1, "integral": True,
     "status": None, "backend": 'a "quoted" \\ back\\slash', 'k"\\': -(10 ** 15) + 1},
    {"x" * 200: "y" * 200, "n": 0.1, "m": 1e300, "b": False},
    {"": "", '"': "\\"},
]


@pytest.mark.parametrize("figures", FLAT)
def test_flat_figures_get_a_bound_of_their_size_not_their_text(figures):
    from tournament.game.team import Team
    from tournament.play.seats import json_text, sized

    cleaned, bound, exact = sized(Team.DEFENDER, figures)
    assert not exact and type(cleaned) is dict and cleaned == figures
    assert len(json_text(figures)) <= bound <= MAX_FIGURES


@pytest.mark.parametrize("figures", [{"n": 10 ** 15}, {"nested": {"a": 1}}, {"n": -(10 ** 15)},
                                     {"é": 1}, {"a": "tab\there"}, {"a": [1, 2]}])
def test_other_figures_are_measured_exactly(figures):
    from tournament.game.team import Team
    from tournament.play.seats import json_text, jsonable, sized

    cleaned, size, exact = sized(Team.DEFENDER, jsonable(figures))
    assert exact and size == len(json_text(cleaned)) == len(cleaned.json)  # type: ignore


def test_the_match_bound_holds_the_exact_sizes_of_bounded_figures():
    from tournament.game.team import Team
    from tournament.play.seats import MAX_MATCH_FIGURES, Clock, LocalSeat, StrategyFailed, sized

    seat = LocalSeat(Recipe("x", lambda: None), Team.DEFENDER, Clock(None))  # type: ignore
    step = {f"k{i}": 0.5 for i in range(40)}  # 400 bytes of JSON, bounded at 1,400
    text, (_, bound, exact) = len(json.dumps(step)), sized(Team.DEFENDER, step)
    assert not exact and bound > 3 * text
    fits = MAX_MATCH_FIGURES // text
    for _ in range(fits):  # the bounds pass the match's bound long before the sizes do
        seat.tally(step, bound, exact)
    assert seat.figure_bytes <= MAX_MATCH_FIGURES
    with pytest.raises(StrategyFailed, match="bytes in the match"):
        seat.tally(step, bound, exact)


def test_a_calls_timer_left_running_between_calls_stops_no_one():
    from tournament.game.team import Team
    from tournament.play.seats import Clock, LocalSeat

    seat = LocalSeat(Recipe("x", lambda: None), Team.DEFENDER, Clock(0.25))  # type: ignore
    with seat.clock:
        _, elapsed = seat._call(lambda: None)  # its timer is left to the next call to stop
        assert elapsed < 0.25  # (a loaded machine may hold this process a while)
        time.sleep(0.5)  # the timer goes off here, between calls: nothing is raised
        with pytest.raises(Exception, match="time limit"):
            seat._call(lambda: time.sleep(1))  # the next call's own timer still stops it
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    clock = Clock(10.0)  # outside ``with`` (the learning environments' opponent) a call
    clock.arm()  # stops its own timer
    clock.disarm()
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_a_clock_in_another_thread_neither_stops_nor_spares_the_main_threads_calls():
    import threading

    from tournament.game.team import Team
    from tournament.play.seats import Clock, LocalSeat, StrategyFailed

    def elsewhere(call: Callable[[], object]) -> threading.Thread:
        def play() -> None:  # a seat made and played off the main thread: its clock unarmed
            recipe = Recipe("y", lambda: None)  # type: ignore
            LocalSeat(recipe, Team.ATTACKER, Clock(10.0))._call(call)

        thread = threading.Thread(target=play)
        thread.start()
        return thread

    def busy() -> None:
        elsewhere(lambda: None).join()  # a call begun and ended there while this one runs
        end = time.perf_counter() + 1.0
        while time.perf_counter() < end:
            pass

    seat = LocalSeat(Recipe("x", lambda: None), Team.DEFENDER, Clock(0.1))  # type: ignore
    t0 = time.perf_counter()
    with seat.clock, pytest.raises(StrategyFailed, match="exceeded the time limit"):
        seat._call(busy)  # still stopped by its own timer
    assert time.perf_counter() - t0 < 0.9
    release = threading.Event()
    with seat.clock:
        seat._call(lambda: None)  # its timer is left running
        thread = elsewhere(release.wait)  # a call in progress there
        time.sleep(0.3)  # the timer goes off between this thread's calls: nothing is raised
        release.set()
        thread.join()


def test_a_call_inside_a_call_leaves_the_outer_one_its_time_limit(thesis):
    from tournament.game.team import Team
    from tournament.play.seats import _heartbeat, set_heartbeat
    from tournament.plugins.manager import shared_strategy_registry

    seen = []

    class Asker(Strategy):
        name = "asker"
        teams = (Team.DEFENDER,)

        def step(self, obs):
            self.enemy_script(3)  # the attacker's script: a call inside this one
            seen.append(int(beat[0]))  # this team is watched again after it
            end = time.monotonic() + 5
            while time.monotonic() < end:  # then past the limit, in Python: interruptible
                pass
            return obs.own

    beat = [0, 0.0]
    set_heartbeat(beat)
    try:
        t0 = time.monotonic()
        record = play_match(thesis, Recipe("asker", Asker, oracle=True),
                            shared_strategy_registry().recipe("scripted", Team.ATTACKER), 1,
                            time_limit=0.5)
    finally:
        set_heartbeat(None)
    assert record.status == "timeout" and record.at_fault == "defender", record.message
    assert "exceeded the time limit of 0.5 s" in record.message  # stopped by its timer
    assert time.monotonic() - t0 < 3 and seen == [1] and _heartbeat[0] is None


def test_the_watchdog_does_not_count_the_enemys_script_time_as_the_askers(thesis):
    """The heartbeat leaves out the time the enemy takes to tell its script, as the asker's
    clock does: an asker within its limit is not seen stuck past it by the watchdog."""
    import threading

    from tournament.game.team import Team
    from tournament.play.seats import set_heartbeat
    from tournament.runs.pool import _Worker

    limit = 0.5

    class Teller(Strategy):
        name = "teller"
        teams = (Team.ATTACKER,)

        def step(self, obs):
            return obs.own

        def script(self, obs, horizon):
            time.sleep(0.8 * limit)  # within its own limit
            return np.tile(obs.own, (horizon, 1))

    class Asker(Strategy):
        name = "asker"
        teams = (Team.DEFENDER,)

        def step(self, obs):
            time.sleep(0.4 * limit)
            for _ in range(3):
                self.enemy_script(1)
            time.sleep(0.4 * limit)  # its own time: 0.8 of its limit
            return obs.own

    beat = [0, 0.0]
    watchdog = _Worker(process=None, conn=None, beat=beat, task={"time_limit": limit})
    stuck, done = [], threading.Event()

    def watch() -> None:
        while not done.is_set():
            if (team := watchdog.stuck()) is not None:
                stuck.append(team)
            time.sleep(0.01)

    thread = threading.Thread(target=watch)
    set_heartbeat(beat)
    thread.start()
    try:
        record = play_match(thesis, Recipe("asker", Asker, oracle=True),
                            Recipe("teller", Teller), 1, time_limit=limit, max_steps=1)
    finally:
        done.set()
        thread.join()
        set_heartbeat(None)
    assert record.status == "normal", record.message
    assert stuck == []


def test_a_fault_in_the_tools_own_code_keeps_its_location():
    import os

    from tournament.game.team import Team
    from tournament.play import seats

    # caught in the tool's code too, as the sandbox child's catch-all catches: every frame
    # of the traceback is the tool's
    here = os.path.join(seats._PLUMBING, "glue.py")
    code = compile("def glue(x):\n    return x[0]\n\ndef run():\n    try:\n"
                   "        glue(None)\n    except TypeError as exc:\n        return exc\n",
                   here, "exec")
    space: dict = {}
    exec(code, space)
    text = seats._describe(Team.DEFENDER, space["run"]())
    assert text.startswith("defender raised TypeError") and 'glue.py", line 2' in text


def test_a_strategy_that_blocks_the_alarm_spares_no_other_call(thesis):
    """A block of SIGALRM made once (in start, say) does not outlast that call: the enemy's
    overrun is still stopped at the limit, not when it ends."""
    from tournament import Team

    class Blocker(Strategy):
        """Blocks the alarm once, then holds."""

        name = "blocker"
        teams = (Team.DEFENDER,)

        def start(self, arena, team, rng):
            super().start(arena, team, rng)
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})

        def step(self, obs):
            return obs.own

    class Sleeper(Strategy):
        """Sleeps well past the limit."""

        name = "sleeper"
        teams = (Team.ATTACKER,)

        def step(self, obs):
            time.sleep(5)
            return obs.own

    t0 = time.monotonic()
    try:
        record = play_match(thesis, Blocker(), Sleeper(), 1, max_steps=2, time_limit=0.2)
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGALRM})
    assert (record.status, record.at_fault) == ("timeout", "attacker")
    assert time.monotonic() - t0 < 3  # stopped at the limit, not 5 s later when it woke
