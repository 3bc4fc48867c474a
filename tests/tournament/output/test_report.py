"""``tournament report`` and ``tournament replay``: files people read, checked as files."""

from __future__ import annotations

import base64
import json
import re

import pytest

from tournament.cli import main
from tournament.runs.store import Store


@pytest.fixture(scope="module")
def run_db(tmp_path_factory):
    db = tmp_path_factory.mktemp("report") / "r.sqlite"
    assert main(["run", "--defenders", "greedy", "lp-defense", "--attackers", "drone",
                 "scripted", "--arenas", "small", "thesis-300", "--seeds", "3", "--jobs", "2",
                 "--db", str(db), "--name", "rep", "--json"]) == 0
    return db


def test_report_files(run_db, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "rep"
    assert main(["report", "rep", "--db", str(run_db), "--out", str(out)]) == 0
    assert "report of rep: 6/6" in capsys.readouterr().err  # every part counted once
    md = (out / "report.md").read_text()
    page = (out / "index.html").read_text()
    order = ("Summary", "Leaderboards", "Meta-game", "Pair tables", "Planning time per step",
             "Matches on the arena", "Configuration and software")  # the result first
    for heading in order:
        assert f"## {heading}" in md and heading in page
    assert [md.index(f"## {h}") for h in order] == sorted(md.index(f"## {h}") for h in order)
    assert re.search(r"\| Best defender \| `[^`]+`, \d\.\d\d \[\d\.\d\d, \d\.\d\d\]", md)
    assert "| Game value |" in md and "| At fault | no strategy" in md
    assert "Representative matches on thesis-300" in md and "(`tournament view " in md
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(images) >= 5 and all((out / p).stat().st_size > 5000 for p in images)
    embedded = re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", page)
    assert len(embedded) == len(images)
    assert all(base64.b64decode(e)[:4] == b"\x89PNG" for e in embedded)
    assert "lp-defense" in md and "thesis-300" in md and "numpy" in md
    for software in ("ortools", "pluggy", "rich", "matplotlib"):  # the solver among them
        assert f"| {software} |" in md
    assert "one for each of the 4 pairings" in md  # every defender x attacker
    assert "| defender | Nash weight | alpha-rank mass |" in md and "vs next" in md


def test_replay_terminal_and_gif(run_db, tmp_path, capsys):
    assert main(["replay", "1", "--db", str(run_db), "--delay", "0"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"step \d+ of \d+", out) and "interceptions" in out
    assert "low-energy zone\narena " in out  # the legend ends its line
    gif = tmp_path / "m.gif"
    assert main(["replay", "1", "--db", str(run_db), "--gif", str(gif)]) == 0
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_replay_and_export_never_overwrite_the_results_database(run_db, tmp_path, capsys):
    kept = run_db.read_bytes()
    assert main(["replay", "1", "--db", str(run_db), "--gif", str(tmp_path / "m.png")]) == 2
    assert "--gif" in capsys.readouterr().err and not (tmp_path / "m.png").exists()
    assert main(["export", "rep", "--db", str(run_db), "--out", str(run_db)]) == 2
    assert "holds a SQLite database" in capsys.readouterr().err
    assert main(["report", "rep", "--db", str(run_db), "--out", str(run_db)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    assert run_db.read_bytes() == kept


def test_a_record_that_does_not_fit_its_arena_names_the_file(tmp_path, capsys):
    assert main(["play", "small", "greedy", "drone", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    data["attacker_positions"][1][0] = 81
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    assert main(["replay", "--record", str(path), "--delay", "0"]) == 2
    assert f"{path}: attacker_positions: sectors off the grid of arena 'small' (ids 0-80)" \
        in capsys.readouterr().err


def test_replay_of_a_play_record(tmp_path, capsys):
    assert main(["play", "small", "greedy", "drone", "--json"]) == 0
    path = tmp_path / "m.json"
    path.write_text(capsys.readouterr().out)
    assert main(["replay", "--record", str(path), "--delay", "0"]) == 0


@pytest.mark.parametrize(("argv", "message"), [
    (["replay"], "give a MATCH id or --record FILE"),
    (["replay", "999"], "no match 999"),
    (["replay", "--record", "none.json"], "none.json: no such record file"),
    (["report", "ghost"], "no run 'ghost'"),
])
def test_errors(run_db, capsys, argv, message):
    assert main([*argv, "--db", str(run_db)]) == 2
    assert message in capsys.readouterr().err


def test_report_in_a_headless_browser(run_db, tmp_path, browser):
    out = tmp_path / "rep"
    assert main(["report", "rep", "--db", str(run_db), "--out", str(out)]) == 0
    page = browser.page((out / "index.html").as_uri())
    try:
        page.wait("[...document.images].every(i => i.complete)")
        widths = page.js("[...document.images].map(i => i.naturalWidth)")
        assert len(widths) >= 5 and all(w > 0 for w in widths)  # every image decodes
        # Every embedded viewer started (a script error would leave some unstarted), the
        # thesis's arena first, and the first shows the record's last positions at its end.
        assert page.js("window.viewers.length") == page.js(
            "document.querySelectorAll('.rfv').length") >= 2
        titles = page.js("[...document.querySelectorAll('.rfv h2')].map(h => h.textContent)")
        assert titles[0].startswith("thesis-300: ") and any(t.startswith("small: ")
                                                            for t in titles)
        match = int(titles[0].split("(match ")[1].split(")")[0])
        with Store(run_db, readonly=True) as store:
            record = store.match_record(match)
        # Keys scroll the page until a viewer is chosen, then drive that one.
        page.js("document.dispatchEvent(new KeyboardEvent('keydown', {key: 'End'}))")
        assert page.js("window.viewers[1].current()") == 0
        page.js("window.viewers[1].root.focus();"
                "document.activeElement.dispatchEvent(new KeyboardEvent('keydown', "
                "{key: 'End', bubbles: true}))")
        assert page.js("window.viewers[1].current()") == page.js("window.viewers[1].steps")
        page.js(f"window.viewers[0].step({record['steps']})")
        assert [u["sector"] for u in page.js("window.viewers[0].positions()")["attackers"]] == (
            record["attacker_positions"][-1])
    finally:
        page.close()


def _match(i, d, a, infil, inter, status="normal", at_fault=None, play=None):
    record = {"defender_positions": [[play if play is not None else i]],
              "attacker_positions": [[0]]}
    return {"id": i, "arena": "thesis-300", "defender": d, "attacker": a, "seed_index": i,
            "status": status, "at_fault": at_fault, "infiltrations": infil,
            "interceptions": inter, "record": record}


def test_viewers_are_chosen_for_what_they_show_and_never_twice_the_same_play():
    from tournament.output.report import _faults, pick_viewers

    matches = [_match(1, "lp", "drone", 0, 3), _match(2, "stay", "drone", 3, 0),
               _match(3, "lp", "script", 1, 1, play=1),  # the same play as match 1
               _match(4, "stay", "script", 0, 0, "timeout", "attacker")]
    boards = {"defenders": [{"strategy": "lp"}], "attackers": [{"strategy": "drone"}]}
    picked = pick_viewers(matches, "thesis-300", boards)
    assert [(why, m["id"]) for why, m in picked] == [
        ("the top defender against the top attacker", 1),
        ("the pairing with the most infiltrations", 2),
        ("a match a strategy was at fault in", 4)]
    assert _faults(matches) == {"script (attacker)": 1}
