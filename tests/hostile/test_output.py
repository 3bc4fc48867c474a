"""What a plugin's text and numbers do to the tool's pages, reports, tables and terminal:
nothing but show as text."""

from __future__ import annotations

import json
import re

import pytest

from tests.conftest import plugins_loaded
from tests.hostile.output_plugin import MARKUP
from tournament.cli import main
from tournament.game.team import Team
from tournament.output.serve import Site
from tournament.output.viewer import viewer_page
from tournament.play.simple import play_match
from tournament.plugins.manager import shared_arena_registry, shared_strategy_registry
from tournament.runs.store import Store


@pytest.fixture
def output_plugin(monkeypatch):
    yield from plugins_loaded(monkeypatch, "tests.hostile.output_plugin", everywhere=True)


def _run(db, *argv):
    assert main(["run", *argv, "--seeds", "1", "--db", str(db), "--name", "r", "--json"]) == 0


def _data_blocks(page: str) -> list[str]:
    return re.findall(r"<script type='application/json' class='rfv-data'>(.*?)</script>", page,
                      re.S)


def test_markup_in_figures_and_faults_leaves_every_viewer_of_a_report_standing(
        output_plugin, tmp_path, capsys, browser):
    """A strategy's figures and its exception's message are text of the viewer's data: one
    that opens a comment and a script inside the data's script element made the browser read
    the rest of the page (every later viewer, the configuration) as that element's text."""
    db = tmp_path / "r.sqlite"
    _run(db, "--defenders", "test-markup", "test-markup:fail=2", "--attackers",
         "drone", "--arenas", "small")
    out = tmp_path / "rep"
    assert main(["report", "r", "--db", str(db), "--out", str(out)]) == 0
    capsys.readouterr()
    page = (out / "index.html").read_text()
    blocks = _data_blocks(page)
    assert len(blocks) >= 2 and all("<" not in b for b in blocks)
    shown = [json.loads(b) for b in blocks]
    assert any(d["match"]["message"] and MARKUP in d["match"]["message"] for d in shown)
    assert any(MARKUP in v for d in shown for column in d["figures"]["defender"]["values"]
               for v in column)
    tab = browser.page((out / "index.html").as_uri())
    try:
        tab.wait("window.viewers")
        assert tab.js("window.viewers.length") == tab.js(
            "document.querySelectorAll('.rfv-data').length") == len(blocks)
        assert tab.js("[...document.querySelectorAll('h2')].some(h => h.textContent === "
                      "'Configuration and software')")
        faults = tab.js("[...document.querySelectorAll('.rfv-fault')].map(e => e.textContent)")
        assert any(f.endswith(MARKUP) for f in faults)  # shown, as text
    finally:
        tab.close()


def test_a_viewer_page_of_a_fault_with_markup_keeps_its_data_whole(output_plugin):
    """``tournament view`` and ``tournament serve``'s match pages: the same data block."""
    arena = shared_arena_registry().resolve("small")
    strategies = shared_strategy_registry()
    record = play_match(arena, strategies.recipe("test-markup:fail=1", Team.DEFENDER),
                        strategies.recipe("drone", Team.ATTACKER), 1, isolation="auto")
    assert record.at_fault == "defender" and MARKUP in record.message
    (block,) = _data_blocks(viewer_page(arena, record.to_dict()))
    assert "<" not in block and MARKUP in json.loads(block)["match"]["message"]


def test_figures_near_the_largest_float_leave_the_tables_standing(output_plugin, tmp_path,
                                                                  capsys):
    """A strategy's LP times are its own word, any finite number: two of 1.7e308 summed
    overflowed and every command that shows the run (run, show, report, serve) failed. A
    plugin's claims are kept in its figures, not in the planning table (a database stored
    before may still hold them there: ``test_summary`` averages those without overflow)."""
    db = tmp_path / "r.sqlite"
    _run(db, "--defenders", "test-boaster", "stay", "--attackers", "drone", "--arenas", "small")
    capsys.readouterr()
    assert main(["show", "r", "--db", str(db), "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)["summary"]
    planning = {r["strategy"]: r for r in shown["planning"]}
    assert "solve_mean_s" not in planning["test-boaster"]
    assert planning["test-boaster"]["mean_s"] < 1.0  # the engine's time
    assert main(["report", "r", "--db", str(db), "--out", str(tmp_path / "rep")]) == 0
    with Store(db, readonly=True) as store:
        run_id = store.run("r").id
    assert Site(db).respond(f"/run/{run_id}").status == 200


def test_a_plugin_arena_is_called_as_it_is_registered(output_plugin, tmp_path, capsys):
    """A plugin arena's own name field was any text: it named the arena in its records (so
    that ``view``, ``replay`` and ``serve`` looked for an arena of that name, and found
    none), its path plots (where ``$...$`` is TeX to matplotlib, and a bad one failed the
    report) and the terminal (escape codes and all)."""
    arena = shared_arena_registry().resolve("test-odd-arena")
    assert arena.name == "test-odd-arena"
    db = tmp_path / "r.sqlite"
    _run(db, "--defenders", "stay", "--attackers", "drone", "--arenas", "test-odd-arena")
    assert main(["report", "r", "--db", str(db), "--out", str(tmp_path / "rep")]) == 0
    assert main(["view", "1", "--db", str(db), "--out", str(tmp_path / "m.html")]) == 0
    capsys.readouterr()
    for argv in (["arena", "test-odd-arena"], ["play", "test-odd-arena", "stay", "drone"]):
        assert main(argv) == 0
        printed = capsys.readouterr()
        assert "\x1b" not in printed.out + printed.err and "\x07" not in printed.out


def test_an_error_quoting_a_plugins_text_prints_none_of_its_escapes(output_plugin, capsys):
    """An error may quote what a plugin gave (here the name of the class of an object in its
    arena's fields): its control characters reach the terminal replaced."""
    assert main(["play", "test-bad-arena", "stay", "drone"]) == 2
    err = capsys.readouterr().err
    assert "test-bad-arena" in err and "where plain data belongs" in err
    assert "\x1b" not in err and "\x07" not in err
