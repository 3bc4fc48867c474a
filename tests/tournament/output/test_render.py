"""Tables and the board as a person reads them: at 80 columns, and without colours."""

from __future__ import annotations

import re

from rich.console import Console

from tournament.cli import main
from tournament.output.render import leaderboard_tables, planning_table, wrappable

LONG = "lp-defense:backend=flow,horizon=10,predictor=g-combined"


def rendered(*tables) -> str:
    console = Console(width=80, record=True, color_system=None)
    for table in tables:
        console.print(table)
    return console.export_text()


def test_numbers_and_names_stay_whole_at_80_columns():
    rows = [{"team": "defender", "strategy": LONG, "steps": 1200, "mean_s": 1.0638,
             "median_s": 0.9, "p95_s": 2.5, "max_s": 14.25, "build_mean_s": 0.5,
             "solve_mean_s": 0.5, "variables_mean": 12272},
            {"team": "attacker", "strategy": "scripted", "steps": 1200, "mean_s": 1e-5,
             "median_s": 1e-5, "p95_s": 1e-5, "max_s": 1e-5}]
    stat = {"mean": 0.42, "low": 0.28, "high": 0.57, "n": 20}
    boards = {"defenders": [{"rank": 1, "strategy": LONG, "matches": 60,
                             "infiltrations_allowed": stat, "interception_rate": stat,
                             "faults": 0}],
              "attackers": [{"rank": 1, "strategy": "scripted", "matches": 60,
                             "infiltrations": stat, "losses": stat, "faults": 0}]}
    text = rendered(planning_table(rows), *leaderboard_tables(boards))
    assert max(len(line) for line in text.splitlines()) <= 80
    for number in ("1064", "14250", "0.010", "12272", "0.42 [0.28, 0.57]"):
        assert number in text, number
    words = re.findall(r"[\w=.-]+", text)
    for part in ("lp-defense", "backend=flow", "horizon=10", "predictor=g-combined"):
        assert part in words, part  # broken only between parameters


def test_wrappable_labels_parse_as_the_same_spec():
    from tournament.variant import parse_variant

    assert parse_variant(wrappable(LONG)) == parse_variant(LONG)


def test_the_strategies_listing_is_compact_and_one_is_shown_in_full(capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")
    assert main(["strategies"]) == 0
    listing = capsys.readouterr().out
    assert len(listing.splitlines()) < 60 and "lp-defense" in listing
    assert main(["strategies", "lp-defense"]) == 0
    detail = capsys.readouterr().out
    assert "horizon" in detail and "N_p" in detail


def test_the_legend_breaks_between_entries_only():
    from tournament.output.render import LEGEND, legend

    entries = LEGEND.split("   ")
    assert legend().plain == LEGEND
    for width in (40, 80, 120):
        lines = legend(width).plain.split("\n")
        assert all(len(line) <= width for line in lines)
        assert [e for line in lines for e in line.split("   ")] == entries
    # an arena's board alone: its own sectors, none of a match's glyphs
    assert legend(match=False).plain == "## obstacle   [] defense zone   - low-energy zone"


def test_a_pair_cell_counts_its_strategies_faults():
    from tournament.output.render import pair_cell

    stat = {"mean": 1.0, "low": 0.5, "high": 1.5, "n": 4}
    cell = {"infiltrations": stat, "interceptions": stat, "identical": 0}
    assert pair_cell({**cell, "faults": 0})[2] is None
    assert pair_cell({**cell, "faults": 1})[2] == "1 fault"
    assert pair_cell({**cell, "faults": 3})[2] == "3 faults"
