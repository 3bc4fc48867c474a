"""The command line: outputs for people and programs, and clear errors with non-zero exits."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from importlib.resources import files

import pytest

from tournament.cli import main
from tournament.cli.common import seconds
from tournament.game.record import MatchRecord


def test_play_json_is_a_match_record(capsys):
    assert main(["play", "thesis-300", "greedy", "drone", "--seed", "4", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    record = MatchRecord.from_dict(data)
    assert record.arena == "thesis-300" and record.seed == 4
    assert data["outcome"]["infiltrations"] + data["outcome"]["interceptions"] <= 3


def test_play_defaults_and_board(capsys):
    assert main(["play"]) == 0
    out = capsys.readouterr().out
    assert "thesis-300" in out and "interceptions" in out
    assert "X0" in out or "D0" in out
    # Without colours (captured output) the DZ, the walls and the legend still show.
    assert "[]" in out and "defense zone" in out and "low-energy zone" in out
    assert main(["play", "walls-300", "--no-board"]) == 0
    assert main(["play", "walls-300"]) == 0
    assert "##" in capsys.readouterr().out


def test_play_takes_an_arena_path(tmp_path, capsys):


    path = tmp_path / "copy.toml"
    path.write_text(files("tournament.arenas").joinpath("small.toml").read_text())
    assert main(["play", str(path), "stay", "drone", "--no-board"]) == 0
    assert "copy" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["play", "nowhere"], "unknown arena 'nowhere'"),
        (["play", "missing.toml"], "missing.toml: no such arena file"),
        (["play", "thesis-300", "gredy"], "unknown strategy 'gredy'"),
        (["play", "thesis-300", "drone"], "plays attacker, not defender"),
        (["play", "thesis-300", "greedy", "drone:speed=x"], "must be a number"),
        (["play", ":ring:", "greedy"], "unknown arena ':ring:'"),  # no emoji made of it
    ],
)
def test_bad_input_gives_one_clear_error(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_bad_arena_file_names_file_and_key(tmp_path, capsys):
    path = tmp_path / "broken.toml"
    path.write_text("width = 5\nheight = 5\ncolour = 1\n")
    assert main(["play", str(path)]) == 2
    err = capsys.readouterr().err
    assert "broken.toml: colour: unknown key" in err


@pytest.mark.parametrize("argv", [["play", "--seed", "-3"], ["play", "--time-limit", "x"],
                                  ["nope"]])
def test_bad_arguments_exit_non_zero(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert "error" in capsys.readouterr().err


def test_arenas_json_gives_geometry(capsys):
    assert main(["arenas", "--json"]) == 0
    items = {i["name"]: i for i in json.loads(capsys.readouterr().out)}
    assert {"thesis-300", "small", "walls-300"} <= set(items)
    thesis = items["thesis-300"]
    for key in ("width", "height", "neighbourhood", "obstacles", "defense_zone", "dz_centre",
                "low_energy_zone", "defenders", "attackers", "max_steps", "rules", "plugin"):
        assert key in thesis
    assert thesis["width"] * thesis["height"] == 300
    assert items["walls-300"]["obstacles"]


def test_tables_for_people(capsys):
    assert main(["arenas"]) == 0
    assert "thesis-300" in capsys.readouterr().out
    assert main(["strategies"]) == 0
    out = capsys.readouterr().out
    assert "random-walk" in out and "assign" in out


def test_a_match_lost_by_a_fault_exits_one(capsys):
    assert main(["play", "small", "stay", "drone", "--max-steps", "1", "--no-board"]) == 0
    assert main(["play", "small", "assign", "drone", "--time-limit", "1e-9", "--json"]) == 1
    record = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert record["status"] == "timeout"


def test_console_script_runs():
    result = subprocess.run([sys.executable, "-m", "tournament.cli", "play", "small", "greedy",
                             "random-walk", "--json"], capture_output=True, text=True,
                            env={"TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD": "1", "PATH": ""},
                            check=False)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["arena"] == "small"


@pytest.mark.parametrize("argv", [
    ["runs", "--db", "/proc/no-such-dir/r.sqlite"],
    ["predict", "thesis-300", "g-alt", "--positions", "3", "--out", "/proc/no-such/x.png"],
])
def test_unwritable_files_give_an_error_not_a_traceback(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error:" in err and "/proc/no-such" in err and "Traceback" not in err


def test_an_empty_database_has_no_run_to_show(tmp_path, capsys):
    missing = tmp_path / "missing.sqlite"
    assert main(["show", "--db", str(missing)]) == 2
    assert "no such results database" in capsys.readouterr().err
    assert not missing.exists()  # reading commands write no file
    from tournament.runs.store import Store

    Store(tmp_path / "empty.sqlite").close()
    assert main(["show", "--db", str(tmp_path / "empty.sqlite")]) == 2
    assert "holds no run yet" in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "message"), [
    (["play", "small", "lp-defense:w_a=nan", "drone"], "w_a: must be a finite number"),
    (["play", "small", "lp-defense:w_a=inf", "drone"], "w_a: must be a finite number"),
    (["play", "small", "stay", "drone", "--engine", "cornell:latency=nan"],
     "latency: must be a finite number"),
    (["play", "small", "stay", "drone", "--engine", "cornell:latency=inf"],
     "latency: must be a finite number"),
    (["play", "small", "stay", "drone", "--time-limit", "inf"], "--time-limit"),
    (["play", "small", "stay", "drone", "--time-limit", "nan"], "--time-limit"),
    (["play", "small", "lp-defense:horizon=1000", "drone"], "horizon must be from 1 to 500"),
    (["play", "small", "lp-defense:horizon=40", "drone"],
     "horizon 40 is longer than a match on arena 'small' (30 steps)"),
    (["run", "--seeds", "100000000", "--arenas", "small"], "--seeds"),
    (["run", "--dask", "foo", "--arenas", "small", "--seeds", "1"], "--dask foo"),
])
def test_numbers_are_checked_where_they_enter(argv, message, tmp_path, capsys):
    db = ["--db", str(tmp_path / "r.sqlite")] if argv[0] == "run" else []
    try:
        code = main([*argv, *db])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_a_nan_latency_in_an_arena_file_is_refused(tmp_path, capsys):
    text = files("tournament.arenas").joinpath("small.toml").read_text()
    path = tmp_path / "lag.toml"
    path.write_text(text + "\n[engine]\nkind = \"cornell\"\nlatency = nan\n")
    assert main(["play", str(path), "stay", "drone"]) == 2
    assert "latency: must be a finite number" in capsys.readouterr().err


def test_a_state_with_more_units_than_the_arena_is_refused(tmp_path, capsys):
    state = tmp_path / "s.json"
    state.write_text('{"defenders": [1, 2, 3, 10, 11], "attackers": [70]}')
    assert main(["plan", "small", "greedy", "--state", str(state)]) == 2
    assert "defenders: 5 units, but arena 'small' has 2 defenders" in capsys.readouterr().err


def test_builtin_packages_cannot_be_shadowed_by_the_current_folder(tmp_path):
    for name in ("arenas", "strategies"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "__init__.py").write_text("raise ImportError('shadowed')\n")
    out = subprocess.run([sys.executable, "-m", "tournament.cli", "arenas", "--json"],
                         cwd=tmp_path, capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    names = {a["name"] for a in json.loads(out.stdout)}
    assert names == {"dlp-9v4", "small", "thesis-300", "walls-300"}


def test_a_bad_plugin_arena_is_an_error_line_not_a_table_cell(tmp_path, capsys):
    from tournament import hookimpl
    from tournament.plugins.manager import get_plugin_manager

    bad = tmp_path / "broken.toml"
    bad.write_text("width = 0\n")

    class BadArena:
        @hookimpl
        def register_arenas(self, register):
            register(bad)

    get_plugin_manager().register(BadArena(), name="bad-arena-plugin")
    try:
        assert main(["arenas"]) == 2
    finally:
        get_plugin_manager().unregister(name="bad-arena-plugin")
    out = capsys.readouterr()
    assert "broken" not in out.out and "thesis-300" in out.out
    assert "arena 'broken' of plugin 'bad-arena-plugin' cannot be loaded" in out.err
    assert "broken.toml: height: is missing" in out.err


def test_arena_checks_and_describes_one_arena(tmp_path, capsys):
    assert main(["arena", "walls-300"]) == 0
    out = capsys.readouterr().out
    assert "valid" in out and "20 x 15 = 300 sectors" in out and "##" in out
    path = tmp_path / "mine.toml"
    path.write_text(files("tournament.arenas").joinpath("small.toml").read_text())
    assert main(["arena", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["source"] == str(path)
    path.write_text("width = 3\n")
    assert main(["arena", str(path)]) == 2
    assert "mine.toml: height: is missing" in capsys.readouterr().err


def test_an_arena_given_as_a_path_is_shown_by_its_name(tmp_path, capsys):
    path = tmp_path / "deep" / "folder" / "mine.toml"
    path.parent.mkdir(parents=True)
    path.write_text(files("tournament.arenas").joinpath("small.toml").read_text())
    assert main(["run", "--arenas", str(path), "--defenders", "stay", "--attackers", "drone",
                 "--seeds", "2", "--db", str(tmp_path / "r.sqlite"), "--jobs", "1"]) == 0
    capsys.readouterr()
    assert main(["show", "--db", str(tmp_path / "r.sqlite")]) == 0
    out = capsys.readouterr().out
    assert "mine: infiltrations" in out and "deep/folder" not in out


def test_every_commands_help_reads_as_written():
    """Descriptions are not %-formatted by argparse, help strings are: neither shows '%%'."""
    import argparse

    from tournament.cli import build_parser

    parser = build_parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert len(subs.choices) >= 10
    for name, sub in subs.choices.items():
        text = sub.format_help()
        assert "%%" not in text and "%(" not in text, name


@pytest.mark.parametrize(("text", "value"), [("none", None), ("off", None), ("0", None),
                                             ("0.0", None), ("2.5", 2.5), ("3600", 3600.0)])
def test_time_limit_zero_none_and_off_mean_no_limit(text, value):
    assert seconds(text) == value


@pytest.mark.parametrize("text", ["-0.5", "3601", "inf", "nan", "x"])
def test_time_limit_out_of_range_names_what_is_allowed(text):
    with pytest.raises(argparse.ArgumentTypeError, match="number of seconds"):
        seconds(text)


def test_a_folder_given_as_an_arena_is_named_so(tmp_path, capsys):
    assert main(["play", str(tmp_path), "--no-board"]) == 2
    assert f"{tmp_path}: is a directory, not an arena file" in capsys.readouterr().err


def test_json_output_is_strict_json():
    from tournament.cli.common import json_text

    text = json_text({"mean_s": float("nan"), "rows": [1.5, float("inf"), {"x": -float("inf")}]})
    assert json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in --json")) == {
        "mean_s": None, "rows": [1.5, None, {"x": None}]}


def test_output_to_a_pipe_is_not_folded_at_80_columns(capsys, monkeypatch):
    from tournament.cli import PIPED_WIDTH

    monkeypatch.delenv("COLUMNS", raising=False)
    assert main(["strategies"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert 80 < max(map(len, lines)) <= PIPED_WIDTH
    monkeypatch.setenv("COLUMNS", "72")  # a width asked for is kept
    assert main(["strategies"]) == 0
    assert max(map(len, capsys.readouterr().out.splitlines())) <= 72


@pytest.mark.parametrize("live", [False, True])
def test_progress_shows_what_is_under_way_as_text_not_markup(live, monkeypatch):
    import io

    from rich.console import Console

    from tournament.cli.common import Steps

    if live:
        monkeypatch.setenv("TOURNAMENT_PROGRESS", "1")
    else:
        monkeypatch.delenv("TOURNAMENT_PROGRESS", raising=False)
    out = io.StringIO()
    console = Console(file=out, width=120, force_terminal=live)
    # a benchmark's id and a variant's parameter: both look like markup tags
    with Steps(console, "bench [x]", 2, every=0.0) as steps:
        steps.advance(1, "test_serve_large_database[/api/state]")
        steps.advance(1, "lp-attack:stage_weights=[1,2]")
    text = out.getvalue()  # a bar shows the last text; plain lines show each
    assert "bench [x]" in text and "stage_weights=[1,2]" in text
    assert live or "[/api/state]" in text


def test_plain_progress_says_the_last_line_once(monkeypatch):
    import io

    from rich.console import Console

    from tournament.cli.common import Steps

    monkeypatch.delenv("TOURNAMENT_PROGRESS", raising=False)
    out = io.StringIO()
    with Steps(Console(file=out, width=120), "matches", 1, every=0.0) as steps:
        steps.advance(1, status="timeout")  # the tick at the last match says what the end would
    assert out.getvalue().splitlines() == ["matches: 1/1, faults 1 (0 s)"]
    out = io.StringIO()
    with Steps(Console(file=out, width=120), "matches", 1, every=0.0) as steps:
        steps.advance(1, "lp-defense vs drone")  # the tick names what is under way, the end not
    assert out.getvalue().splitlines() == ["matches: 1/1 lp-defense vs drone (0 s)"]


def test_progress_counts_strategies_faults_and_the_tools_errors_apart(monkeypatch):
    import io

    from rich.console import Console

    from tournament.cli.common import Steps

    monkeypatch.delenv("TOURNAMENT_PROGRESS", raising=False)
    out = io.StringIO()
    with Steps(Console(file=out, width=120), "matches", 4, every=3600.0) as steps:
        for status in ("normal", "crash", "illegal_move", "worker_crash"):
            steps.advance(1, status=status)
    assert out.getvalue().splitlines()[-1] == "matches: 4/4, faults 2, errors 1 (0 s)"
