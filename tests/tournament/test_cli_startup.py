"""The command line starts light: ``--help`` and ``--version`` import no heavy module."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tournament import choices

HEAVY = ("numpy", "scipy", "matplotlib", "ortools", "rich", "pluggy", "tournament.game.arena",
         "tournament.runs.store", "tournament.play.seats", "typing")
"""Kept out of ``--help``: the heavy packages, and typing (about 4 ms, a tenth of the
interpreter's own start)."""

PROBE = """
import sys
already = set(sys.modules)  # what the interpreter's own start-up (site, .pth files) loaded
import contextlib, io, json
from tournament.cli import build_parser, main
sub = next(a for a in build_parser()._actions if a.dest == "command")
found = {}
for argv in [["--help"], ["--version"], *([name, "--help"] for name in sub.choices)]:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
        main(argv)
    found[" ".join(argv)] = sorted(m for m in set(sys.modules) - already
                                   if m.split(".")[0] in HEAVY or m in HEAVY)
print(json.dumps(found))
"""


def test_help_and_version_import_nothing_heavy():
    out = subprocess.run([sys.executable, "-c", f"HEAVY = {HEAVY!r}\n{PROBE}"],
                         capture_output=True, text=True, check=True).stdout
    found = json.loads(out)
    assert len(found) >= 20  # --help, --version and every subcommand's --help
    assert {argv: mods for argv, mods in found.items() if mods} == {}


def test_choices_match_the_modules_that_use_them():
    from tournament.game.record import STATUSES
    from tournament.game.team import Team
    from tournament.play.seats import DEFAULT_MEMORY_LIMIT, ISOLATIONS
    from tournament.play.simple import DEFAULT_TIME_LIMIT
    from tournament.runs.store import NOT_REUSED

    assert choices.ISOLATIONS == ISOLATIONS
    assert choices.DEFAULT_MEMORY_LIMIT == DEFAULT_MEMORY_LIMIT
    assert choices.DEFAULT_TIME_LIMIT == DEFAULT_TIME_LIMIT
    assert tuple(t.value for t in Team) == choices.TEAMS
    assert choices.MATCH_STATUSES == STATUSES + NOT_REUSED


OPTIONAL = ("gymnasium", "pettingzoo", "matplotlib", "ortools", "dask", "distributed")


def test_a_match_of_cheap_strategies_imports_no_optional_or_solver_package():
    # `play small greedy drone` is the quick start's first command: it needs numpy and
    # scipy.sparse, no learning stack, plotting, LP solver or cluster, and no database.
    no_store = ["sqlite3", "tournament.runs.store", "tournament.runs.runner"]
    probe = ("import contextlib, io, json, sys\nfrom tournament.cli import main\n"
             "with contextlib.redirect_stdout(io.StringIO()):\n"
             "    code = main(['play', 'small', 'greedy', 'drone'])\n"
             f"print(json.dumps([code, sorted({{m.split('.')[0] for m in sys.modules}}"
             f" & set({OPTIONAL!r})), sorted(set(sys.modules) & set({no_store!r}))]))")
    code, found, stored = json.loads(subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout)
    assert code == 0
    assert found == [] and stored == []


def _commands(parser) -> dict:
    return next(a for a in parser._actions if a.dest == "command").choices


def test_each_command_module_names_the_commands_it_registers():
    import argparse
    import importlib

    from tournament.cli import COMMANDS, build_parser

    every = _commands(build_parser())
    named = [name for names in COMMANDS.values() for name in names]
    assert named == list(every)  # each command named once, by its own module, in order
    for module, names in COMMANDS.items():
        alone = argparse.ArgumentParser().add_subparsers(dest="command")
        importlib.import_module(f"tournament.cli.{module}").register(alone)
        assert list(alone.choices) == list(names)
        for name in names:
            assert list(_commands(build_parser(name))) == list(names)
            assert _commands(build_parser(name))[name].format_help() == \
                every[name].format_help()


def test_an_unknown_command_is_refused_with_every_command_listed(capsys):
    import pytest

    from tournament.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["plya"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'plya' (did you mean play?); choose from play, plan" in err
    assert "league" in err


def test_an_option_the_command_has_not_is_refused_with_its_own_usage(capsys):
    import pytest

    from tournament.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["play", "small", "greedy", "drone", "--seeds", "3"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: tournament play ")
    assert "tournament play: error: unrecognized arguments: --seeds 3 (did you mean --seed?)" in err


def test_a_bad_value_is_refused_with_the_usage_in_one_line_where_it_is_long(capsys):
    import pytest

    from tournament.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["run", "--seeds", "-3"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err == ("usage: tournament run [options] ...  (tournament run --help lists them)\n"
                   "tournament run: error: argument --seeds: -3 is not from 1 to 100000\n")


def test_the_bare_command_prints_its_help(capsys):
    from tournament.cli import main

    assert main([]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: tournament") and "play" in out and "league" in out


def test_a_commands_console_loads_rich_at_its_first_output():
    probe = ("import sys\nfrom tournament.cli.common import deferred_console\n"
             "console = deferred_console(width=40)\n"
             "before = 'rich' in sys.modules\n"
             "console.print('[bold]ready[/bold]')\n"
             "with console:\n    console.print(console.width)\n"
             "print(before, 'rich.console' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["ready", "40", "False", "True"]


def test_the_script_ends_with_the_collector_frozen_however_main_ends(monkeypatch):
    import gc

    import tournament.cli as cli

    frozen = []
    monkeypatch.setattr(gc, "freeze", lambda: frozen.append(True))
    monkeypatch.setattr(cli, "main", lambda: 3)
    assert cli.entry() == 3 and frozen == [True]

    def refused() -> int:
        raise SystemExit(2)

    monkeypatch.setattr(cli, "main", refused)
    with pytest.raises(SystemExit):
        cli.entry()
    assert frozen == [True, True]


def test_a_ctrl_c_before_a_command_begins_is_one_line_and_130(monkeypatch, capsys):
    import tournament.cli as cli

    def loading() -> int:  # a Ctrl-C while main still imports what the command needs
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "main", loading)
    assert cli.entry() == 130
    out = capsys.readouterr()
    assert out.err == "interrupted\n" and out.out == ""


def test_the_installed_script_and_module_run_entry():
    import tomllib

    from tests.conftest import ROOT

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["tournament"] == "tournament.cli:entry"
    assert "sys.exit(entry())" in (ROOT / "tournament" / "cli" / "__main__.py").read_text()


BIG_OUTPUT = """
import sys
import tournament.cli.listing as listing
from tournament.cli import entry

def flood(args, console):  # more than a pipe holds: the writer meets the closed pipe
    for _ in range(10_000):
        sys.stdout.write("x" * 1000 + "\\n")
    return 0

listing.cmd_arenas = flood
sys.exit(entry())
"""


def test_a_reader_that_goes_away_ends_the_command_quietly():
    process = subprocess.Popen([sys.executable, "-c", BIG_OUTPUT, "arenas"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert process.stdout.read(10) == b"x" * 10
    process.stdout.close()  # as `| head -c 10` does
    err = process.stderr.read()
    assert process.wait(timeout=60) == 1
    assert err == b""  # no traceback, no "Broken pipe", nothing at exit


OTHER_PIPE = """
import sys
import tournament.cli.listing as listing
from tournament.cli import entry

def lost(args, console):  # a worker's pipe, not standard output, broke
    raise BrokenPipeError(32, "Broken pipe")

listing.cmd_arenas = lost
sys.exit(entry())
"""


def test_a_broken_pipe_other_than_standard_output_is_an_error():
    done = subprocess.run([sys.executable, "-c", OTHER_PIPE, "arenas"], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2
    assert "error: Broken pipe" in done.stderr
