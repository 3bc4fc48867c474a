"""The sandbox: what a machine's protections allow, and what a run says of them."""

from __future__ import annotations

import textwrap

import pytest

from tournament.cli import main
from tournament.errors import EntryError
from tournament.game.team import Team
from tournament.play import sandbox
from tournament.play.simple import play_match
from tournament.plugins import manager as plugins_module
from tournament.plugins.manager import shared_arena_registry, shared_strategy_registry
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import check_config, run_tournament
from tournament.runs.store import Store

BARE = sandbox.Protections(None, False, False, ("bubblewrap (Debian/Ubuntu package "
                                                "'bubblewrap'): test",))


@pytest.fixture
def no_bubblewrap(monkeypatch):
    monkeypatch.setattr(sandbox, "protections", lambda: BARE)


def test_isolation_sandbox_refuses_to_start_without_bubblewrap(no_bubblewrap, tmp_path,
                                                              capsys):
    config = TournamentConfig(defenders=("greedy",), attackers=("drone",), arenas=("small",),
                              seeds=1, isolation="sandbox")
    with pytest.raises(EntryError, match="needs bubblewrap"):
        check_config(config)
    db = tmp_path / "r.sqlite"
    assert main(["run", "--isolation", "sandbox", "--defenders", "greedy", "--attackers",
                 "drone", "--arenas", "small", "--seeds", "1", "--db", str(db)]) == 2
    assert "needs bubblewrap" in capsys.readouterr().err and not db.exists()
    assert main(["play", "small", "greedy", "drone", "--isolation", "sandbox"]) == 2
    assert "needs bubblewrap" in capsys.readouterr().err


def test_a_run_says_once_what_is_missing_and_records_its_level(no_bubblewrap, tmp_path,
                                                              capsys):
    db = tmp_path / "r.sqlite"
    assert main(["run", "--isolation", "process", "--defenders", "stay", "--attackers",
                 "drone", "--arenas", "small", "--seeds", "1", "--jobs", "1", "--db",
                 str(db)]) == 0
    out, err = capsys.readouterr()
    assert err.count("missing: bubblewrap") == 1 and "missing" not in out  # a note: stderr
    with Store(db, readonly=True) as store:
        assert store.run().versions["sandbox"] == "process"


def test_the_level_of_a_run_on_this_machine(tmp_path):
    config = TournamentConfig(defenders=("stay",), attackers=("drone",), arenas=("small",),
                              seeds=1, isolation="none", name="n")
    with Store(tmp_path / "r.sqlite") as store:
        run = run_tournament(store, config, jobs=1).run
        assert store.run(run.id).versions["sandbox"] == "none"
    assert sandbox.level_of("auto") == sandbox.protections().level in sandbox.LEVELS


def test_the_match_budget_is_the_tournaments_to_set(tmp_path, capsys):
    db = tmp_path / "r.sqlite"
    # `stay` thinks for microseconds: the defender's LP steps, not a descheduled attacker,
    # spend the 5 ms first however loaded the machine is
    assert main(["run", "--defenders", "lp-defense", "--attackers", "stay", "--arenas",
                 "thesis-300", "--seeds", "1", "--jobs", "1", "--match-budget", "0.005",
                 "--db", str(db), "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["run"]["config"]["match_budget"] == 0.005
    with Store(db, readonly=True) as store:
        (row,) = store.matches(store.run().id)
    assert row["status"] == "timeout" and row["at_fault"] == "defender"
    assert "thinking time for the match" in row["message"]
    with pytest.raises(SystemExit) as bad_flag:
        main(["run", "--match-budget", "x", "--db", str(db)])
    assert bad_flag.value.code == 2
    bad = tmp_path / "bad.toml"
    bad.write_text("match_budget = -1\n")
    assert main(["run", str(bad), "--db", str(db)]) == 2
    assert "match_budget" in capsys.readouterr().err


@pytest.mark.skipif(sandbox.protections().level != "sandbox", reason="needs bubblewrap")
def test_what_the_sandbox_reads_under_tmp_stays_readable(tmp_path, monkeypatch):
    """A plugin and the files exposed to the sandbox may live under /tmp, which each child
    covers with a /tmp of its own: the child still reads them, and cannot write them."""
    data = tmp_path / "data.txt"
    data.write_text("kept")
    plugin = tmp_path / "tmp_plugin.py"
    plugin.write_text(textwrap.dedent(f'''
        from tournament import Decision, Strategy, Team, hookimpl


        class Reader(Strategy):
            """Defender that reads a file it was given, and tries to change it."""

            name = "tmp-reader"
            teams = (Team.DEFENDER,)

            def step(self, obs):
                with open({str(data)!r}) as f:
                    text = f.read()
                try:
                    open({str(data)!r}, "a").close()
                    wrote = True
                except OSError:
                    wrote = False
                return Decision(obs.own, {{"text": text, "wrote": wrote}})


        @hookimpl
        def register_strategies(register):
            register(Reader)
        '''))
    monkeypatch.setenv("TOURNAMENT_PLUGINS", str(plugin))
    monkeypatch.setattr(plugins_module, "_pm", None)
    monkeypatch.setattr(sandbox, "EXPOSED", set())
    sandbox.expose(data)
    try:
        strategies = shared_strategy_registry()
        record = play_match(shared_arena_registry().resolve("small"),
                            strategies.recipe("tmp-reader", Team.DEFENDER),
                            strategies.recipe("drone", Team.ATTACKER), 1, isolation="auto",
                            max_steps=2)
    finally:
        plugins_module._pm = None
    assert record.status == "normal", record.message
    assert record.figures["defender"][0] == {"text": "kept", "wrote": False}
