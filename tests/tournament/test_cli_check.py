"""``tournament check``: exit 0 when a strategy conforms, 1 with problems, 2 on bad input."""

from __future__ import annotations

import json

from tournament.cli import main


def test_a_conforming_strategy_exits_zero(capsys):
    assert main(["check", "greedy", "--arenas", "small", "--max-steps", "5"]) == 0
    out = capsys.readouterr().out
    assert "no problems" in out and "small" in out


def test_problems_exit_one_in_plain_words(test_plugins, capsys):
    assert main(["check", "test-raiser", "--arenas", "small", "--max-steps", "5",
                 "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is False and report["isolation"] == "auto"
    (problem,) = [p for p in report["problems"] if p["kind"] == "strategy_error"]
    assert "it raised an error" in problem["message"] and "planned failure" in problem["message"]
    assert '(File "' in problem["message"] and ", line " in problem["message"]  # where


def test_bad_input_exits_two(capsys):
    assert main(["check", "no-such-strategy"]) == 2
    assert "unknown strategy 'no-such-strategy'" in capsys.readouterr().err


def test_a_check_says_at_once_what_it_plays_when_output_is_not_a_terminal(capsys):
    """Piped or captured, the check's first match is named on stderr before it is played (a
    slow strategy's check said nothing for half a minute); the report alone is on stdout."""
    assert main(["check", "greedy", "--arenas", "small", "--max-steps", "2"]) == 0
    captured = capsys.readouterr()
    assert captured.err.startswith("checking greedy: defender on small (1 of 1)")
    assert "checking" not in captured.out
