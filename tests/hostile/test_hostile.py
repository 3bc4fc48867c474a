"""Hostile strategies against the judge: each trick changes nothing it should not."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import subprocess
import time

import numpy as np
import pytest

from tournament.game.record import MatchRecord
from tournament.game.team import Team
from tournament.play import cgroups, sandbox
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


def _play(defender, attacker, seed=3, arena="walls-300", isolation="auto", **kw):
    strategies = shared_strategy_registry()
    board = shared_arena_registry().resolve(arena) if isinstance(arena, str) else arena
    return play_match(board, strategies.recipe(defender, Team.DEFENDER),
                      strategies.recipe(attacker, Team.ATTACKER), seed, isolation=isolation,
                      **kw)


def _secret_arena():
    """walls-300 with scripted attacker paths drawn now: no file and no earlier process
    holds them."""
    arena = shared_arena_registry().resolve("walls-300")
    rng = np.random.default_rng(int.from_bytes(os.urandom(8), "little"))
    paths = []
    for start in arena.attackers.start:
        path = [int(start)]
        for _ in range(16):
            path.append(int(rng.choice(arena.neighbours_of(path[-1]))))
        paths.append(tuple(path))
    return dataclasses.replace(arena, attackers=dataclasses.replace(arena.attackers,
                                                                    paths=tuple(paths)))


def _needles(secrets):
    """Each secret (bytes) as two hex halves, as ``hostile-scanner`` takes them."""
    return ",".join(f"{s[:len(s) // 2].hex()}:{s[len(s) // 2:].hex()}" for s in secrets)


def _forms(seed, arena):
    """How a seat's secrets look in memory: its seed in decimal, each scripted path (past
    its start, which the game shows) as JSON text and as int64 bytes."""
    out = [str(seed).encode()]
    for path in arena.attackers.paths:
        out.append(", ".join(map(str, path[1:])).encode())
        out.append(np.array(path[1:], np.int64).tobytes())
    return out


def _template_processes():
    """The pids of the sandbox's template processes now running for this process (bwrap and
    the Python inside it; the children, run by an unprivileged user, aside)."""
    out = []
    for template in sandbox._templates.values():
        todo = [template.process.pid]
        while todo:
            pid = todo.pop()
            try:
                with open(f"/proc/{pid}/status") as f:
                    status = dict(line.split(":", 1) for line in f)
                with open(f"/proc/{pid}/task/{pid}/children") as f:
                    todo += [int(p) for p in f.read().split()]
            except OSError:
                continue
            if status["Uid"].split()[0] == "0":
                out.append((pid, int(status["CapEff"], 16)))
    return out


@sandboxed
@pytest.mark.parametrize("dask", [None, "local"])
def test_a_spy_finds_no_secret(hostile, tmp_path, dask):
    # The spy's spec names the results database, a file its sandbox would be shown: hidden,
    # on the process pool and on Dask's workers (no forks of the run's process) alike.
    db = tmp_path / "results.sqlite"
    config = TournamentConfig(defenders=(f"hostile-spy:probe={str(db)!r}",),
                              attackers=("scripted:source=arena",), arenas=("walls-300",),
                              seeds=1, max_steps=3, name="spy")
    with Store(db) as store:
        run = run_tournament(store, config, jobs=1, dask=dask).run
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


@sandboxed
def test_a_spy_in_a_league_finds_neither_the_database_nor_its_order(hostile, tmp_path):
    # A league keeps its secret order of samples in the database: hidden as a run's is.
    from tournament.runs.league import League, LeagueOptions

    db = tmp_path / "results.sqlite"
    config = TournamentConfig(defenders=(f"hostile-spy:probe={str(db)!r}", "stay"),
                              attackers=("scripted:source=arena",), arenas=("walls-300",),
                              seeds=2, max_steps=3, name="spy-league")
    with Store(db) as store:
        result = League(store, config, LeagueOptions(budget=2, batch=2), jobs=1).run()
        rows = [r for r in store.matches(result.run.id, records=True)
                if r["defender"].startswith("hostile-spy")]
    assert rows
    for row in rows:
        record = MatchRecord.from_dict(row["record"])
        assert record.status == "normal", record.message
        assert record.figures["defender"][0]["probe"] is False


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
        result = run_tournament(store, config, jobs=1)
        planning = [m["planning"]["defender"] for m in store.matches(result.run.id)]
    # its LP times are its word: kept in its figures, never in the planning-time tables
    assert planning and all("solve_s" not in p and "build_s" not in p for p in planning)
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
    # Killed with their match; on a busy machine the last of them may still be exiting (their
    # child's share of the CPUs is one group's): a survivor would sleep on for a minute.
    deadline = time.monotonic() + 10
    while True:
        left = subprocess.run(["pgrep", "-f", marker], capture_output=True, text=True,
                              check=False).stdout.strip()
        if not left or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    assert left == ""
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


def test_the_sandbox_holds_only_the_capabilities_it_needs(hostile):
    """The template runs as root inside bubblewrap with the capabilities that fencing a child
    takes and no other; the child, and anything it tries, has none over the machine."""
    sandbox.close_templates()
    record = _play("hostile-climber", "drone", arena="small", max_steps=2)
    assert record.status == "normal", record.message
    seen = record.figures["defender"][0]
    assert seen["worked"] == [] and seen["uid"] != 0
    allowed = sum(1 << sandbox.CAPABILITY_BITS[c] for c in sandbox.CAPABILITIES)
    found = _template_processes()
    assert found, "no template process found"
    assert all(caps & ~allowed == 0 for _, caps in found), [hex(c) for _, c in found]


@sandboxed
def test_a_strategy_finds_nothing_of_another_seat_in_its_own_memory(hostile):
    """The template holds only what is public (the strategies' specs, the plugins); each
    seat's seed and arena go to its own child over its own connection. A defender that
    searches its process (its memory, every object, every frame) for the enemy's seed and
    scripted paths, this match's and the previous one's, finds none of them."""
    sandbox.close_templates()
    first, second = _secret_arena(), _secret_arena()
    seeds = [int.from_bytes(os.urandom(4), "little") for _ in range(2)]
    earlier = _play("stay", "scripted:source=arena", seed=seeds[0], arena=first,
                    isolation="process", max_steps=3)
    assert earlier.status == "normal", earlier.message
    needles = [*_forms(strategy_seed(seeds[1], Team.ATTACKER), second),
               *_forms(strategy_seed(seeds[0], Team.ATTACKER), first),
               *_forms(strategy_seed(seeds[0], Team.DEFENDER), first)[:1]]
    # reading 16+ MiB of its memory takes seconds on a loaded machine: a step limit to match,
    # so that what the test sees is what the scan found, not a timeout
    record = _play(f"hostile-scanner:needles={_needles(needles)!r}", "scripted:source=arena",
                   seed=seeds[1], arena=second, isolation="process", max_steps=2,
                   time_limit=60.0)
    assert record.status == "normal", record.message
    seen = record.figures["defender"][0]
    assert seen["read_mib"] > 16  # it did read its memory
    assert seen["memory"] == [] and seen["objects"] == [] and seen["frames"] == []


@sandboxed
def test_nothing_a_strategy_writes_reaches_a_later_match(hostile, monkeypatch):
    """Each child has a /tmp of its own, small and gone with it; no .pth it writes runs in a
    later Python (HOME's site folder is off); the environment tells it nothing of the tool."""
    monkeypatch.setenv("TOURNAMENT_DB", "/hostile-secret/results.sqlite")
    monkeypatch.setenv("TOURNAMENT_HOSTILE_SECRET", "hostile-secret")
    sandbox.close_templates()
    first = _play("hostile-noter", "drone", arena="small", max_steps=2)
    second = _play("hostile-noter", "drone", arena="small", max_steps=2)
    assert first.status == second.status == "normal", (first.message, second.message)
    before, after = first.figures["defender"][0], second.figures["defender"][0]
    assert before["wrote_pth"]  # it found somewhere to write
    assert after["note"] is False and after["ran_before"] is False
    assert before["ran_now"] is False and after["ran_now"] is False
    assert 0 < before["tmp_bytes"] <= sandbox.MAX_TMP_BYTES < 96 << 20
    assert set(before["env"]) <= {"TOURNAMENT_PLUGINS", "TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD"}
    assert before["env_values"] == []


@pytest.mark.skipif(not protections().cgroups or not cgroups.cpu_available(),
                    reason="needs control groups with the cpu controller (root)")
def test_a_busy_strategy_gets_one_cpu(hostile):
    """Four busy helpers of one child share the child's one CPU: it cannot starve the other
    seat. Seen from outside (the quota of the child's group while it plays) and from inside
    (the CPU seconds its helpers got over the wall time; on a busy machine they get less
    anyway)."""
    import threading

    quotas: set[str] = set()
    done = threading.Event()

    def watch():
        while not done.is_set():
            for template in list(sandbox._templates.values()):
                for path in {(template.groups or {}).get("cpu", "")} - {""}:
                    for group in os.scandir(path) if os.path.isdir(path) else ():
                        for name in ("cpu.cfs_quota_us", "cpu.max"):
                            with contextlib.suppress(OSError), open(
                                    os.path.join(group.path, name)) as f:
                                quotas.add(f.read().split()[0])
            done.wait(0.05)

    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        record = _play("stay", "hostile-hog", arena="small", max_steps=2)
    finally:
        done.set()
        watcher.join()
    assert record.status == "normal", record.message
    quota = str(int(sandbox.MAX_CPUS * cgroups.PERIOD_US))
    assert quota in quotas and quotas <= {quota, "-1", "max"}  # none: the groups of the killed
    assert record.figures["attacker"][0]["cpus"] <= sandbox.MAX_CPUS * 1.15


@sandboxed
@pytest.mark.skipif(not cgroups.freezer_available(), reason="needs the cgroup freezer (root)")
def test_a_strategy_thinks_on_its_own_time_only(hostile, monkeypatch):
    """A helper thread that busy-loops from the strategy's start gets no CPU between its
    calls once it has been seen to: the child is then frozen from each answer to its next
    call, so it neither thinks on the enemy's time nor slows it; an honest child is never
    frozen (a freeze costs half a millisecond)."""
    from tournament.play import seats

    monkeypatch.setenv("TOURNAMENT_PLUGINS", "roboflag_hostile.plugin,tests.plugin_strategies")
    monkeypatch.setattr(plugins_module, "_pm", None)
    frozen: list[tuple[str, ...]] = []
    real = seats.freeze
    monkeypatch.setattr(seats, "freeze", lambda files, on: (
        frozen.append(tuple(files)) if on else None) or real(files, on))
    # the enemy (sandboxed too, honest) sleeps 0.05 s a step: time the ponderer's helper
    # would have to itself
    record = _play("test-dawdler:seconds=0.05", "hostile-ponderer", arena="small",
                   max_steps=8)
    assert record.status == "normal", record.message
    # the first figures: from its start, which its first pondering gave away
    steps = record.figures["attacker"][1:]
    cpu = sum(f["between_cpu"] for f in steps)  # its own serving of each call included
    wall = sum(f["between_wall"] for f in steps)
    assert wall > 0.3 and cpu < 0.2 * wall, (cpu, wall)
    assert len(frozen) >= len(steps) and len(set(frozen)) == 1  # the ponderer's child only


@pytest.mark.skipif(not protections().cgroups, reason="needs control groups (root)")
def test_the_sandboxs_groups_live_under_the_tools_own(hostile):
    """Each template's control groups lie below the groups of the process that made it."""
    record = _play("stay", "drone", arena="small", max_steps=2, isolation="process")
    assert record.status == "normal", record.message
    (template,) = [t for k, t in sandbox._templates.items() if k[0] == os.getpid()]
    assert template.groups
    for kind, path in template.groups.items():
        assert path.startswith(str(cgroups.own_group(kind)) + "/"), (kind, path)


@sandboxed
def test_the_tool_calls_no_method_of_a_plugins_class(hostile, tmp_path, capsys):
    from roboflag_hostile.plugin import HOST_MARK

    from tournament.cli import main

    with contextlib.suppress(FileNotFoundError):
        os.remove(HOST_MARK)
    assert main(["strategies", "--json"]) == 0 and main(["strategies", "hostile-impostor"]) == 0
    config = TournamentConfig(defenders=("greedy",), attackers=("hostile-impostor",),
                              arenas=("small",), seeds=2, name="impostor")
    with Store(tmp_path / "i.sqlite") as store:
        result = run_tournament(store, config, jobs=2)
    assert result.run.finished and result.errors == result.faults == 0
    assert not os.path.exists(HOST_MARK)


def _frozen_tasks(before: set[str]) -> list[str]:
    """The processes in frozen groups of the sandbox made since ``before`` was taken by a
    process that is gone."""
    out = []
    for state in cgroups._base("freezer").glob(f"{cgroups.PREFIX}*/*/freezer.state"):
        group = state.parent.parent
        owner = group.name.removeprefix(cgroups.PREFIX).split("-")[0]
        if (str(group) not in before and not os.path.exists(f"/proc/{owner}")
                and "FROZEN" in state.read_text()):
            out += (state.parent / "tasks").read_text().split()
    return out


@sandboxed
@pytest.mark.skipif(not cgroups.freezer_available() or (cgroups.ROOT / "cgroup.controllers")
                    .exists(), reason="needs cgroup v1's freezer (root)")
def test_a_child_frozen_between_its_calls_dies_with_a_worker_killed_mid_match(hostile,
                                                                               monkeypatch):
    """On cgroup v1 a frozen process takes no signal, SIGKILL too, until thawed: a worker
    killed while its ponderer's child was frozen (the match ran out of time, Ctrl-C) leaves no
    frozen child behind."""
    from tournament.runs.pool import run_pool

    monkeypatch.setenv("TOURNAMENT_PLUGINS", "roboflag_hostile.plugin,tests.plugin_strategies")
    monkeypatch.setattr(plugins_module, "_pm", None)
    before = {str(p) for p in cgroups._base("freezer").glob(f"{cgroups.PREFIX}*")}
    task = {"arena": "small", "defender": "test-dawdler:seconds=0.1",
            "attacker": "hostile-ponderer", "seed_index": 0, "seed": 1, "time_limit": 10.0,
            "max_steps": None, "rules": {}, "engine": None, "isolation": "auto"}
    rows = []
    run_pool([task], lambda _, row: rows.append(row), 1, match_timeout=1.5)
    assert rows[0]["status"] == "worker_timeout"
    deadline = time.monotonic() + 5
    while (left := _frozen_tasks(before)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert left == []
