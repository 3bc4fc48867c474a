"""The sandbox: what a machine's protections allow, and what a run says of them."""

from __future__ import annotations

import pytest

from tournament.cli import main
from tournament.errors import EntryError
from tournament.play import sandbox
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
    out = capsys.readouterr().out
    assert out.count("missing: bubblewrap") == 1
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
    assert main(["run", "--defenders", "lp-defense", "--attackers", "scripted", "--arenas",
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
