"""``tournament run``, ``runs``, ``show`` and ``export`` from the command line."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from tournament import digests
from tournament.cli import main
from tournament.runs.store import Store

ARGS = ["--defenders", "greedy", "stay", "--attackers", "drone", "--arenas", "small",
        "--seeds", "3", "--jobs", "1"]


@pytest.fixture
def db(tmp_path):
    return str(tmp_path / "results.sqlite")


def test_run_json_then_runs_show_export(db, capsys, tmp_path):
    assert main(["run", *ARGS, "--db", db, "--name", "cli", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["played"] == 6 and out["run"]["name"] == "cli" and out["run"]["finished"]
    boards = out["summary"]["leaderboards"]
    assert boards["defenders"][0]["strategy"] == "greedy"

    assert main(["run", *ARGS, "--db", db, "--name", "cli", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["played"] == 0  # resumed: nothing left

    assert main(["runs", "--db", db, "--json"]) == 0
    runs = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in runs] == ["cli"] and runs[0]["stored"] == 6

    assert main(["show", "cli", "--db", db, "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["summary"]["pairs"]["small"]["greedy"]["drone"]["infiltrations"]["n"] == 3

    assert main(["export", "cli", "--db", db, "--format", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(rows) == 6 and {r["defender"] for r in rows} == {"greedy", "stay"}

    path = tmp_path / "out.json"
    assert main(["export", "cli", "--db", db, "--format", "json", "--out", str(path)]) == 0
    data = json.loads(path.read_text())
    assert len(data["matches"]) == 6 and data["matches"][0]["record"]["arena"] == "small"


def test_tables_for_people(db, capsys):
    assert main(["run", *ARGS, "--db", db]) == 0
    out = capsys.readouterr().out
    assert "Defenders" in out and "Attackers" in out and "Planning time" in out
    assert main(["show", "--db", db]) == 0
    assert "small: infiltrations" in capsys.readouterr().out
    assert main(["runs", "--db", db]) == 0
    assert "6 / 6" in capsys.readouterr().out


def test_a_tournament_file(db, capsys, tmp_path):
    path = tmp_path / "cup.toml"
    path.write_text('defenders = ["assign"]\nattackers = ["scripted"]\narenas = ["small"]\n'
                    "seeds = 2\n")
    assert main(["run", str(path), "--db", db, "--jobs", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["run"]["name"] == "cup" and out["played"] == 2


@pytest.mark.parametrize(("argv", "message"), [
    (["run", "nope.toml"], "nope.toml: no such tournament file"),
    (["run", "--defenders", "nope", "--arenas", "small", "--seeds", "1"], "unknown strategy"),
    (["run", "--attackers", "greedy", "--arenas", "small", "--seeds", "1"],
     "plays defender, not attacker"),
    (["run", "--arenas", "nowhere", "--seeds", "1"], "arenas: unknown arena 'nowhere'"),
    (["show", "ghost"], "no run 'ghost'"),
    (["export", "ghost"], "no run 'ghost'"),
])
def test_errors(db, capsys, argv, message):
    Store(db).close()  # an empty results database
    assert main([*argv, "--db", db]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(("config", "argv", "message"), [
    ('defenders = ["scripted"]\nattackers = ["drone"]\narenas = ["small"]\n', [],
     "cup.toml: defenders: strategy 'scripted' plays attacker, not defender"),
    ('defenders = ["greedy"]\nattackers = ["drone"]\narenas = ["small", "small"]\n', [],
     "cup.toml: arenas: 'small' is listed twice"),
    ('defenders = ["greedy"]\nattackers = ["drone"]\narenas = ["lost/x.toml"]\n', [],
     "cup.toml: arenas: "),
    ('defenders = ["greedy"]\nattackers = ["drone"]\narenas = ["small"]\n',
     ["--defenders", "stay", "stay:"], "error: defenders: 'stay' is listed twice"),
    ('defenders = ["greedy"]\nattackers = ["drone"]\narenas = ["small"]\n',
     ["--arenas", "small", "small"], "error: arenas: 'small' is listed twice"),
    ('defenders = ["greedy"]\nattackers = ["drone", "drone:speed=1"]\narenas = ["small"]\n', [],
     "cup.toml: attackers: 'drone:speed=1' and 'drone' are one variant ('drone', its "
     "defaults left out): list it once"),
])
def test_a_bad_entry_names_its_file_or_option_and_makes_no_database(tmp_path, capsys, config,
                                                                     argv, message):
    path = tmp_path / "cup.toml"
    path.write_text(config + "seeds = 1\n")
    db = tmp_path / "r.sqlite"
    assert main(["run", str(path), *argv, "--db", str(db)]) == 2
    assert message in capsys.readouterr().err
    assert not db.exists()


@pytest.mark.parametrize("name", ["", "a/b", "line\nbreak", "x" * 101])
def test_a_run_name_that_cannot_name_a_folder_is_refused(tmp_path, capsys, name):
    db = tmp_path / "r.sqlite"
    with pytest.raises(SystemExit) as info:
        main(["run", "--arenas", "small", "--seeds", "1", "--name", name, "--db", str(db)])
    assert info.value.code == 2 and "--name" in capsys.readouterr().err
    assert not db.exists()


def test_resume_needs_the_database_and_makes_none(tmp_path, capsys):
    db = tmp_path / "none.sqlite"
    assert main(["run", "--resume", "cup", "--db", str(db)]) == 2
    assert "no such results database" in capsys.readouterr().err and not db.exists()


def test_an_empty_database_variable_means_the_default(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TOURNAMENT_DB", "")
    assert main(["runs"]) == 2
    assert "tournament.sqlite: no such results database" in capsys.readouterr().err


def test_a_non_database_file_is_refused(tmp_path, capsys):
    bad = tmp_path / "bad.sqlite"
    bad.write_text("this is not sqlite")
    assert main(["runs", "--db", str(bad)]) == 2
    assert "not a results database" in capsys.readouterr().err
    assert bad.read_text() == "this is not sqlite"  # nothing lost


def test_matches_lists_and_filters_and_delete_removes_a_run(tmp_path, capsys):
    db = str(tmp_path / "m.sqlite")
    assert main(["run", "--name", "m", "--defenders", "stay", "greedy", "--attackers", "drone",
                 "--arenas", "small", "--seeds", "3", "--db", db, "--jobs", "1"]) == 0
    out, err = capsys.readouterr()
    assert "matches: 6/6" in err and "matches: 6/6" not in out  # plain progress, on stderr
    assert out.startswith("run m (id 1) in ")  # stdout: the results alone
    assert main(["matches", "m", "--defender", "greedy", "--json", "--db", db]) == 0
    listed = json.loads(capsys.readouterr().out)["matches"]
    assert len(listed) == 3 and {m["defender"] for m in listed} == {"greedy"}
    assert main(["replay", str(listed[0]["id"]), "--gif", str(tmp_path / "m.gif"),
                 "--db", db]) == 0
    assert "drawing frames: " in capsys.readouterr().err  # progress (stderr), no terminal
    assert main(["matches", "m", "--status", "timeout", "--json", "--db", db]) == 0
    assert json.loads(capsys.readouterr().out)["matches"] == []
    assert main(["delete", "m", "--db", db]) == 2  # not a terminal: --yes needed
    assert "--yes" in capsys.readouterr().err
    assert main(["delete", "m", "--yes", "--db", db]) == 0
    assert "its 6 matches" in capsys.readouterr().out
    assert main(["show", "m", "--db", db]) == 2


def test_show_has_the_metagame_and_compare_measures_a_difference(db, capsys):
    assert main(["run", "--name", "g", "--defenders", "greedy", "stay", "--attackers", "drone",
                 "scripted", "--arenas", "small", "--seeds", "4", "--db", db, "--jobs", "1"]) == 0
    out = capsys.readouterr().out
    assert "Meta-game, defenders" in out and "vs next" in out and "game value" in out
    assert main(["show", "g", "--db", db, "--json"]) == 0
    game = json.loads(capsys.readouterr().out)["summary"]["metagame"]
    assert game["defenders"] == ["greedy", "stay"] and game["rounds"] > 0
    assert sum(e["mean"] for e in game["nash"]["attackers"]) == pytest.approx(1)

    assert main(["compare", "stay", "greedy", "g", "--db", db, "--json"]) == 0
    compared = json.loads(capsys.readouterr().out)
    assert compared["team"] == "defender"
    overall = compared["differences"]["overall"]
    assert overall["n"] == 8 and set(compared["differences"]) == {"small", "overall"}
    assert main(["compare", "stay", "greedy", "--db", db]) == 0
    assert "stay minus greedy" in capsys.readouterr().out
    assert main(["compare", "stay", "greedy", "--by", "opponent", "--db", db, "--json"]) == 0
    by = json.loads(capsys.readouterr().out)
    assert by["by"] == "opponent"
    assert set(by["differences"]) == {"drone", "scripted", "overall"}
    assert by["differences"]["drone"]["n"] + by["differences"]["scripted"]["n"] == overall["n"]
    assert by["differences"]["overall"] == overall

    assert main(["compare", "stay", "drone", "--db", db]) == 2
    err = capsys.readouterr().err
    assert "not two strategies of one team" in err and "their attackers: drone" in err
    assert main(["compare", "stay", "greedy", "--team", "attacker", "--db", db]) == 2
    assert "do not both play attacker" in capsys.readouterr().err


def test_the_capture_rule_is_a_tournament_option_recorded_with_each_match(db, capsys):
    assert main(["run", "--name", "adj", "--defenders", "greedy", "--attackers", "drone",
                 "--arenas", "small", "--seeds", "2", "--capture", "adjacent", "--db", db,
                 "--jobs", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["run"]["config"]["rules"] == {"capture": "adjacent"}
    with Store(db, readonly=True) as store:
        records = [m["record"] for m in store.matches(out["run"]["id"], records=True)]
    assert len(records) == 2 and all(r["rules"]["capture"] == "adjacent" for r in records)


def test_filters_and_comparisons_name_what_the_run_has(tmp_path, capsys):
    db = str(tmp_path / "f.sqlite")
    assert main(["run", "--name", "f", "--defenders", "stay", "greedy", "--attackers", "drone",
                 "--arenas", "small", "--seeds", "2", "--db", db]) == 0
    capsys.readouterr()
    assert main(["matches", "f", "--arena", "thesis-300", "--db", db]) == 2
    assert "--arena thesis-300: run 'f' has no such arena (small)" in capsys.readouterr().err
    assert main(["matches", "f", "--strategy", "assign", "--db", db]) == 2
    assert "run 'f' has no such strategy (drone, greedy, stay)" in capsys.readouterr().err
    assert main(["matches", "f", "--db", db]) == 0  # its hints name the database
    assert f"tournament replay ID --db {db}, or in the browser: tournament view ID --db {db}" \
        in " ".join(capsys.readouterr().out.split())
    assert main(["matches", "f", "--defender", "greedy:", "--json", "--db", db]) == 0
    assert len(json.loads(capsys.readouterr().out)["matches"]) == 2  # read as the run labels it
    assert main(["compare", "greedy", "greedy", "f", "--db", db]) == 2
    assert "FIRST and SECOND are both 'greedy'" in capsys.readouterr().err
    assert main(["compare", "greedy", "gredy", "f", "--db", db]) == 2
    assert "'gredy' plays in no run read (did you mean greedy?)" in capsys.readouterr().err
    assert main(["compare", "greedy:", "stay", "f", "--json", "--db", db]) == 0
    assert json.loads(capsys.readouterr().out)["first"] == "greedy"
    assert main(["compare", "drone:speed=1", "drone", "--db", db]) == 2  # one variant
    assert "FIRST and SECOND are both 'drone'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stopped:
        main(["matches", "f", "--status", "bogus", "--db", db])
    assert stopped.value.code == 2
    assert "--status: invalid choice: 'bogus' (choose from 'normal'," in capsys.readouterr().err


def test_delete_makes_no_database(tmp_path, capsys):
    db = tmp_path / "none.sqlite"
    assert main(["delete", "x", "--yes", "--db", str(db)]) == 2
    assert "no such results database" in capsys.readouterr().err and not db.exists()


def test_a_strategy_is_entered_into_the_latest_run_playing_only_its_matches(db, capsys):
    assert main(["run", *ARGS, "--db", db, "--name", "base"]) == 0
    capsys.readouterr()
    assert main(["run", "--add-defenders", "assign", "--add-attackers", "scripted", "--db", db,
                 "--jobs", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    config, added = out["run"]["config"], out["run"]["name"]
    assert config["defenders"] == ["greedy", "stay", "assign"]
    assert config["attackers"] == ["drone", "scripted"]
    assert (out["played"], out["reused"]) == (12, 6)  # 3 x 2 x 3 = 18, 6 of them stored
    assert main(["matches", out["run"]["name"], "--db", db, "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)["matches"]
    assert sum(m["reused"] is not None for m in listed) == 6
    assert main(["run", "--base", "base", "--add-arenas", "thesis-300", "--db", db,
                 "--max-steps", "3", "--jobs", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["run"]["config"]["arenas"] == ["small", "thesis-300"]
    assert out["reused"] == 0  # another step limit: every match plays again
    assert main(["run", "--add-defenders", "greedy", "--base", "base", "--db", db,
                 "--json"]) == 0  # held already: the base run itself, nothing to play
    out = json.loads(capsys.readouterr().out)
    assert (out["run"]["name"], out["played"]) == ("base", 0)
    assert main(["run", "--add-attackers", "drone:speed=1", "--base", "base", "--db", db,
                 "--json"]) == 0  # held under another spelling (its default written out)
    out = json.loads(capsys.readouterr().out)
    assert (out["run"]["name"], out["played"]) == ("base", 0)
    assert main(["run", "--add-defenders", "assign", "--add-attackers", "scripted", "--db", db,
                 "--base", added, "--jobs", "1", "--json"]) == 0  # entered twice
    out = json.loads(capsys.readouterr().out)
    assert (out["run"]["name"], out["played"]) == (added, 0)
    assert main(["run", "--base", "base", "--db", db]) == 2
    assert main(["run", "--base", "base", "--add-defenders", "assign", "--defenders", "stay",
                 "--db", db]) == 2
    assert main(["run", "--resume", "base", "--add-defenders", "assign", "--db", db]) == 2
    capsys.readouterr()
    assert main(["run", "--resume", "base", "--seeds", "20", "--seed", "0", "--time-limit",
                 "none", "--db", db]) == 2  # each would be ignored: said, not dropped
    assert ("--resume base: finishes the run as it was configured, so --seeds, --seed, "
            "--time-limit would change nothing") in capsys.readouterr().err
    capsys.readouterr()
    assert main(["run", "--base", "base", "--add-defenders", "gredy", "--db", db]) == 2
    assert "error: --add-defenders: unknown strategy 'gredy'" in capsys.readouterr().err
    assert main(["runs", "--db", db]) == 0
    text = capsys.readouterr().out
    assert "The default tournament: defenders stay, greedy, assign, lp-defense" in text


def test_run_help_names_the_default_tournament(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "defenders stay, greedy, assign, lp-defense" in text
    assert "arenas small, thesis-300, walls-300" in text and "--add-defenders" in text


def test_compare_reads_every_run_where_the_two_met_the_same_opponents(db, capsys):
    assert main(["run", *ARGS, "--db", db, "--name", "a"]) == 0
    assert main(["run", "--defenders", "assign", "--attackers", "drone", "--arenas", "small",
                 "--seeds", "2", "--jobs", "1", "--db", db, "--name", "b"]) == 0
    capsys.readouterr()
    assert main(["compare", "stay", "assign", "--db", db, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["differences"]["overall"]["n"] == 2  # seeds 0 and 1 against drone
    assert out["runs"] == [{"run": "a", "matches": 2}, {"run": "b", "matches": 2}]
    assert main(["compare", "stay", "assign", "a", "--db", db]) == 2  # not both in run a
    assert main(["compare", "stay", "assign", "--db", db]) == 0
    assert "from 4 matches of 2 run(s): a (2), b (2)" in capsys.readouterr().out
    assert main(["compare", "stay", "assign:target=intercept", "--db", db, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["second"] == "assign"  # its default written out


def test_matches_and_export_write_each_match_as_it_is_read(db, capsys, monkeypatch):
    from tournament.cli import runs

    assert main(["run", *ARGS, "--db", db, "--name", "s"]) == 0
    capsys.readouterr()
    read, written = [], []
    real = Store.matches

    def counted(self, *args, **kwargs):
        for m in real(self, *args, **kwargs):
            read.append(m["id"])
            yield m

    monkeypatch.setattr(Store, "matches", counted)
    write = runs.write_json_rows

    def spy(out, head, key, rows):
        class Out:
            def write(self, text):
                written.append(len(read))
                out.write(text)

        return write(Out(), head, key, rows)

    monkeypatch.setattr(runs, "write_json_rows", spy)
    for argv in (["matches", "s", "--json"], ["export", "s", "--format", "json"]):
        read.clear(), written.clear()
        assert main([*argv, "--db", db]) == 0
        out = json.loads(capsys.readouterr().out)
        assert len(out["matches"]) == 6 and [m["id"] for m in out["matches"]] == read
        assert written[:3] == [0, 1, 2]  # the head, then each match once it is read
    assert main(["matches", "s", "--json", "--limit", "2", "--db", db]) == 0
    assert len(json.loads(capsys.readouterr().out)["matches"]) == 2


def test_json_rows_are_written_as_json_dumps_writes_them():
    from tournament.cli.runs import write_json_rows

    for head, rows in (({"run": "a"}, []), ({"run": {"id": 1}}, [{"x": 1}, {"y": [2.5]}]),
                       ({}, [{"x": None}])):
        out = io.StringIO()
        assert write_json_rows(out, head, "matches", iter(rows)) == len(rows)
        assert out.getvalue() == json.dumps({**head, "matches": rows}) + "\n"


@pytest.mark.parametrize("budget", ["6", "18"])  # a league that stopped, one complete
def test_an_addition_passes_over_a_leagues_run(tmp_path, capsys, budget):
    db = str(tmp_path / "p.sqlite")
    assert main(["run", "--defenders", "stay", "--attackers", "drone", "--arenas", "small",
                 "--seeds", "1", "--jobs", "1", "--db", db, "--name", "standing"]) == 0
    capsys.readouterr()
    assert main(["league", "--generate", "3", "3", "--arenas", "small", "--seeds", "2",
                 "--budget", budget, "--batch", "6", "--jobs", "1", "--db", db, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["stopped"] == (
        "budget" if budget == "6" else "complete")
    assert main(["runs", "--db", db, "--json"]) == 0
    league = json.loads(capsys.readouterr().out)[-1]
    assert league["league"] and (league["finished"] is None) == (budget == "6")
    assert main(["run", "--add-defenders", "greedy", "--db", db, "--jobs", "1",
                 "--json"]) == 0
    out, err = capsys.readouterr()
    assert "adding defenders greedy to the latest finished run, 'standing'" in err
    assert json.loads(out)["run"]["config"]["defenders"] == ["stay", "greedy"]


def test_entering_what_an_unfinished_run_holds_plays_none_of_it(tmp_path, capsys):
    db = str(tmp_path / "l.sqlite")
    assert main(["league", "--generate", "3", "3", "--arenas", "small", "--seeds", "2",
                 "--budget", "6", "--batch", "6", "--jobs", "1", "--db", db, "--json"]) == 0
    name = json.loads(capsys.readouterr().out)["run"]["name"]
    assert main(["run", "--add-defenders", "greedy", "--base", name, "--db", db,
                 "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert "--add-defenders greedy: run 'league-" in err and "is unfinished (6 of 18" in err
    assert main(["matches", "--db", db, "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["matches"]) == 6  # nothing more played


def test_where_leagues_played_every_run_an_addition_is_made_to_the_default_tournament(
        tmp_path, capsys):
    import argparse

    from tournament.cli.run import _base_config
    from tournament.runs.config import TournamentConfig

    db = str(tmp_path / "only.sqlite")
    assert main(["league", "--generate", "2", "2", "--arenas", "small", "--seeds", "1",
                 "--jobs", "1", "--db", db, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["run"]["league"]
    args = argparse.Namespace(db=db, base=None)
    assert _base_config(args) == TournamentConfig()
    assert args.based_on.startswith("the default tournament (leagues played every run")


def test_a_fault_of_the_file_is_not_blamed_on_an_addition_of_the_same_name(tmp_path, capsys):
    path = tmp_path / "cup.toml"
    path.write_text('arenas = ["small"]\nattackers = ["drone"]\ndefenders = ["greedy:bogus=1"]\n')
    assert main(["run", str(path), "--add-defenders", "greedy",
                 "--db", str(tmp_path / "c.sqlite")]) == 2
    assert capsys.readouterr().err.startswith(f"error: {path}: defenders: strategy 'greedy'")


@pytest.mark.parametrize("given", ["none", "0"])
def test_no_time_limit_given_on_the_command_line_is_kept(db, capsys, given):
    assert main(["run", *ARGS, "--time-limit", given, "--match-budget", given, "--db", db,
                 "--json"]) == 0
    config = json.loads(capsys.readouterr().out)["run"]["config"]
    assert (config["time_limit"], config["match_budget"]) == (None, None)  # not the defaults
    assert main(["run", *ARGS, "--db", db, "--name", "limited", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["run"]["config"]["time_limit"] == 10.0


def test_a_run_on_dask_without_dask_is_refused_before_any_database_is_made(tmp_path, capsys,
                                                                           monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "distributed" else real(name, *a))
    for command in (["run", *ARGS], ["league", "--generate", "4", "4", "--arenas", "small"]):
        db = tmp_path / "none.sqlite"
        assert main([*command, "--dask", "local", "--db", str(db)]) == 2
        assert "--dask needs Dask: pip install" in capsys.readouterr().err
        assert not db.exists()


def test_report_and_export_say_when_a_run_is_unfinished_and_an_empty_one_has_no_report(
        tmp_path, capsys, monkeypatch):
    from tournament.runs.store import Store

    db = str(tmp_path / "u.sqlite")
    assert main(["league", "--generate", "3", "3", "--arenas", "small", "--seeds", "2",
                 "--budget", "6", "--batch", "6", "--jobs", "1", "--db", db, "--json"]) == 0
    league = json.loads(capsys.readouterr().out)["run"]["name"]
    assert main(["report", "--db", db, "--out", str(tmp_path / "r")]) == 0
    assert ("holds 6 of its 18 matches (a league that stopped, budget): the report covers"
            in capsys.readouterr().err)
    assert main(["export", league, "--db", db, "--out", str(tmp_path / "m.csv")]) == 0
    assert "holds 6 of its 18 matches (a league that stopped, budget)" in capsys.readouterr().err
    assert main(["runs", "--db", db, "--json"]) == 0
    (listed,) = json.loads(capsys.readouterr().out)
    assert (listed["stopped"], listed["finished"]) == ("budget", None)
    monkeypatch.setenv("COLUMNS", "200")  # the table's columns unfolded
    assert main(["runs", "--db", db]) == 0
    assert "league stopped: budget" in capsys.readouterr().out
    with Store(db) as store:
        store.create_run("empty", {}, {}, 4)
    assert main(["report", "empty", "--db", db, "--out", str(tmp_path / "e")]) == 2
    assert "run 'empty' has no match stored yet: nothing to report" in capsys.readouterr().err
    assert not (tmp_path / "e").exists()


def test_a_stored_run_listing_one_variant_two_ways_is_still_resumed(db, capsys):
    from tournament.runs.config import TournamentConfig
    from tournament.runs.store import Store

    old = TournamentConfig(defenders=("greedy",), attackers=("drone", "drone:speed=1"),
                           arenas=("small",), seeds=1, name="old")  # made before it was refused
    with Store(db) as store:
        store.create_run("old", old.to_dict(), {}, old.total)
    assert main(["run", "--resume", "old", "--db", db, "--jobs", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["played"] == 2


def test_printed_commands_name_a_database_other_than_the_default(monkeypatch):
    from tournament.runs.store import db_option

    monkeypatch.delenv("TOURNAMENT_DB", raising=False)
    assert db_option("tournament.sqlite") == ""
    assert db_option("my results.sqlite") == " --db 'my results.sqlite'"
    monkeypatch.setenv("TOURNAMENT_DB", "a.sqlite")
    assert db_option("a.sqlite") == ""
    assert db_option("tournament.sqlite") == " --db tournament.sqlite"


def test_an_addition_to_a_run_whose_plugin_is_not_loaded_names_the_run(db, test_plugins,
                                                                      monkeypatch, capsys):
    from tournament.plugins import manager

    assert main(["run", "--defenders", "greedy", "test-raiser", "--attackers", "drone",
                 "--arenas", "small", "--seeds", "1", "--db", db, "--name", "plugged",
                 "--jobs", "1"]) == 0
    capsys.readouterr()
    monkeypatch.delenv("TOURNAMENT_PLUGINS")  # a new shell, without the plugin
    monkeypatch.setattr(manager, "_pm", None)
    assert main(["run", "--add-defenders", "stay", "--db", db, "--jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert "defenders: 'test-raiser' is not registered here" in err
    assert "the latest run, 'plugged'," in err and "--base RUN" in err


def test_a_base_run_missing_strategies_of_both_teams_names_them_all():
    from tournament.cli.run import _base_strategies_known
    from tournament.errors import SpecError
    from tournament.runs.config import TournamentConfig

    config = TournamentConfig(defenders=["greedy", "gone-d"], attackers=["gone-a", "drone",
                                                                         "gone-b:x=1"])
    with pytest.raises(SpecError) as caught:
        _base_strategies_known(config, "old", latest=False)
    assert str(caught.value).startswith("defenders: 'gone-d'; attackers: 'gone-a', "
                                        "'gone-b:x=1' are not registered here, and run 'old'")


def test_an_addition_says_which_run_it_adds_to(db, capsys):
    small = ["--attackers", "drone", "--arenas", "small", "--seeds", "1", "--db", db,
             "--jobs", "1"]
    assert main(["run", "--defenders", "stay", "--name", "first", *small]) == 0
    assert main(["run", "--defenders", "greedy", "--name", "later", *small]) == 0
    capsys.readouterr()
    assert main(["run", "--add-defenders", "assign", "--db", db, "--jobs", "1"]) == 0
    out, err = capsys.readouterr()
    assert ("adding defenders assign to the latest finished run, 'later' (--base RUN names "
            "another)" in err)
    assert "adding" not in out
    assert main(["run", "--add-defenders", "assign", "--base", "first", "--db", db,
                 "--jobs", "1"]) == 0
    assert "adding defenders assign to run 'first'\n" in capsys.readouterr().err


def test_serve_of_a_missing_database_names_its_argument_not_an_option(tmp_path, capsys):
    assert main(["serve", str(tmp_path / "none.sqlite")]) == 2
    err = capsys.readouterr().err
    assert "none.sqlite: no such results database (tournament run makes one)" in err
    assert "--db" not in err


def test_compare_across_runs_takes_each_match_from_the_latest_run_holding_it(db, capsys):
    # a strategy played again under --name after an edit: the new run's matches are read
    small = ["--attackers", "drone", "--arenas", "small", "--seeds", "2", "--jobs", "1",
             "--db", db]
    assert main(["run", "--defenders", "stay", "greedy", "--name", "old", *small]) == 0
    assert main(["run", "--defenders", "stay", "greedy", "--name", "new", *small]) == 0
    capsys.readouterr()
    assert main(["compare", "stay", "greedy", "--db", db, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"] == [{"run": "new", "matches": 4}]


def test_compare_across_runs_leaves_out_matches_of_code_changed_since(db, capsys, monkeypatch):
    """A strategy edited since a run that alone holds some of its pairings: those matches
    are not compared with the new code's, and compare says so; named, the run is compared
    as it was stored."""
    from tournament.runs import identity

    common = ["--arenas", "small", "--seeds", "2", "--jobs", "1", "--db", db]
    assert main(["run", "--defenders", "stay", "greedy", "--attackers", "drone", "scripted",
                 "--name", "old", *common]) == 0
    real = identity.code_version
    monkeypatch.setattr(identity, "code_version", lambda cls, plugin=None: (
        "greedy, edited" if getattr(cls, "name", "") == "greedy" else real(cls, plugin)))
    monkeypatch.setattr(digests, "code_stamp", lambda: "edited")  # an edit of the tool's own
    assert main(["run", "--defenders", "stay", "greedy", "--attackers", "drone", "--name",
                 "new", *common]) == 0
    capsys.readouterr()
    assert main(["compare", "stay", "greedy", "--db", db, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["runs"] == [{"run": "new", "matches": 4}]  # not old's greedy v scripted
    assert out["left_out"] == {"other_code": {"old": 4}, "unchecked": []}
    assert main(["compare", "stay", "greedy", "--db", db]) == 0
    assert "left out the matches of these strategies that other code or settings played" in (
        capsys.readouterr().out)
    assert main(["compare", "stay", "greedy", "old", "--db", db, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"] == [{"run": "old", "matches": 8}]

def test_compare_of_a_strategy_whose_every_match_is_of_other_code_says_so(db, capsys,
                                                                          monkeypatch):
    """Edited since every run that holds it: not "plays in no run read" (it does), but why
    its matches are left out, and what to do."""
    from tournament.runs import identity

    assert main(["run", "--defenders", "stay", "greedy", "--attackers", "drone", "--arenas",
                 "small", "--seeds", "1", "--jobs", "1", "--db", db, "--name", "old"]) == 0
    real = identity.code_version
    monkeypatch.setattr(identity, "code_version", lambda cls, plugin=None: (
        "greedy, edited" if getattr(cls, "name", "") == "greedy" else real(cls, plugin)))
    monkeypatch.setattr(digests, "code_stamp", lambda: "edited")  # an edit of the tool's own
    capsys.readouterr()
    assert main(["compare", "greedy", "stay", "--db", db]) == 2
    err = " ".join(capsys.readouterr().err.split())
    assert "every stored match of 'greedy' in the runs read was played by other code" in err
    assert "plays in no run read" not in err
    assert main(["compare", "greedy", "stay", "old", "--db", db]) == 0  # as that run stored it


def test_an_addition_the_base_holds_already_is_said_to_be_there(db, capsys):
    assert main(["run", "--defenders", "stay", "--attackers", "drone", "--arenas", "small",
                 "--seeds", "1", "--jobs", "1", "--db", db, "--name", "base"]) == 0
    capsys.readouterr()
    assert main(["run", "--add-defenders", "stay", "greedy", "--db", db, "--jobs", "1"]) == 0
    assert ("adding defenders greedy to the latest finished run, 'base' (--base RUN names "
            "another) (defenders stay: held there already, played where missing or stored "
            "from other code)"
            in capsys.readouterr().err)


def test_a_tournament_file_that_names_no_defenders_says_the_default_ones_play(db, capsys,
                                                                             tmp_path):
    path = tmp_path / "attackers-only.toml"
    path.write_text('attackers = ["drone"]\narenas = ["small"]\nseeds = 1\n')
    assert main(["run", str(path), "--defenders", "stay", "--db", db, "--jobs", "1"]) == 0
    assert "names no" not in capsys.readouterr().err  # given on the command line
    assert main(["run", str(path), "--db", db, "--jobs", "1", "--json", "--name", "all"]) == 0
    captured = capsys.readouterr()
    assert (f"note: {path} names no defenders: the default defenders play (stay, greedy, "
            "assign, lp-defense)") in " ".join(captured.err.split())
    assert json.loads(captured.out)["run"]["total"] == 4


def test_an_addition_held_already_under_a_new_name_says_what_it_plays(db, capsys):
    """``--add-defenders X --name NEW`` where the base holds X: a new run of the base's
    configuration, not "nothing new"."""
    assert main(["run", "--defenders", "stay", "--attackers", "drone", "--arenas", "small",
                 "--seeds", "1", "--jobs", "1", "--db", db, "--name", "base"]) == 0
    capsys.readouterr()
    assert main(["run", "--add-defenders", "stay", "--name", "again", "--db", db, "--jobs",
                 "1", "--json"]) == 0
    captured = capsys.readouterr()
    assert ("run 'again': the configuration of the latest finished run, 'base' (--base RUN "
            "names another) again, its stored matches reused where nothing that plays them "
            "changed") in " ".join(captured.err.split())
    assert json.loads(captured.out)["reused"] == 1


def test_compare_leaves_out_only_the_matches_on_an_arena_changed_since(db, capsys, tmp_path):
    from tests.conftest import ROOT

    arena = tmp_path / "mine.toml"
    text = (ROOT / "arenas" / "small.toml").read_text()
    arena.write_text(text)
    common = ["--defenders", "stay", "greedy", "--attackers", "drone", "--seeds", "2",
              "--jobs", "1", "--db", db]
    assert main(["run", "--arenas", "small", str(arena), "--name", "old", *common]) == 0
    arena.write_text(text.replace("max_steps = 30", "max_steps = 29"))
    from tournament.plugins import manager

    manager._ARENAS.clear()  # as a new command would: this process read the file before
    capsys.readouterr()
    assert main(["compare", "stay", "greedy", "--db", db, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["runs"] == [{"run": "old", "matches": 4}]  # its small matches, unchanged
    assert out["left_out"]["other_code"] == {"old": 4}  # those on the arena edited since


def test_a_report_names_the_pairings_stored_from_other_code(db, capsys, tmp_path, monkeypatch):
    from tournament.runs import identity

    assert main(["run", *ARGS, "--db", db, "--name", "edited"]) == 0
    capsys.readouterr()
    real = identity.code_version
    monkeypatch.setattr(identity, "code_version", lambda cls, plugin=None: (
        "edited" if cls.name == "stay" else real(cls, plugin)))
    monkeypatch.setattr(digests, "code_stamp", lambda: "edited")  # an edit of the tool's own
    assert main(["report", "edited", "--db", db, "--out", str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err
    assert "note:" in err and "stay (defenders)" in err
    text = (tmp_path / "r" / "report.md").read_text()
    assert "of its pairings were stored from other code or settings" in text
    assert "`stay` against `drone`" in text


def test_show_and_matches_name_the_pairings_stored_from_other_code(db, capsys, monkeypatch):
    from tournament.runs import identity

    assert main(["run", *ARGS, "--db", db, "--name", "edited"]) == 0
    capsys.readouterr()
    assert main(["show", "--db", db, "--json"]) == 0  # nothing changed: nothing named
    assert json.loads(capsys.readouterr().out)["changed_pairings"] == []
    real = identity.code_version
    monkeypatch.setattr(identity, "code_version", lambda cls, plugin=None: (
        "edited" if cls.name == "stay" else real(cls, plugin)))
    monkeypatch.setattr(digests, "code_stamp", lambda: "edited")  # an edit of the tool's own
    assert main(["show", "--db", db]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "note: 1 pairing(s) of run 'edited', of stay (defenders), were stored from other" in out
    assert main(["show", "--db", db, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["changed_pairings"] == [["stay", "drone"]]
    assert main(["matches", "--db", db]) == 0
    assert "of stay (defenders), were stored from other" in " ".join(
        capsys.readouterr().out.split())


def test_a_run_of_the_tools_own_code_keeps_its_stamp_until_other_code_writes_into_it(
        db, tmp_path, monkeypatch):
    from tournament.runs.store import Store

    arena = tmp_path / "mine.toml"
    arena.write_text((Path(__file__).parents[2] / "arenas" / "small.toml").read_text())
    assert main(["run", *ARGS, "--db", db, "--name", "own"]) == 0
    assert main(["run", "--defenders", "stay", "--attackers", "drone", "--arenas", str(arena),
                 "--seeds", "1", "--jobs", "1", "--db", db, "--name", "file"]) == 0
    with Store(db) as store:
        own = store.run("own")
        assert store.stamp(own.id) == digests.code_stamp()
        assert store.stamp(store.run("file").id) is None  # an arena file: checked each time
        # a match written by other code (an older tool on the same database): no stamp
        columns = [c[1] for c in store.db.execute("PRAGMA table_info(matches)")
                   if c[1] not in ("id", "seed_index")]
        store.db.execute(f"INSERT INTO matches ({', '.join(columns)}, seed_index) SELECT "
                         f"{', '.join(columns)}, 99 FROM matches WHERE run_id = ? LIMIT 1",
                         (own.id,))
        assert store.stamp(own.id) is None
    assert main(["run", "--resume", "own", "--db", db]) == 0
    with Store(db) as store:
        assert store.stamp(store.run("own").id) is None  # not stamped again: checked each time
    assert main(["run", "--defenders", "stay", "--attackers", "drone", "--arenas", "small",
                 "--seeds", "1", "--jobs", "1", "--db", db, "--name", "later"]) == 0
    monkeypatch.setattr("tournament.runs.runner.code_stamp", lambda: "other code")
    assert main(["run", "--resume", "later", "--db", db]) == 0
    with Store(db) as store:
        assert store.stamp(store.run("later").id) is None  # resumed by other code
