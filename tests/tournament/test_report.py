"""``tournament report`` and ``tournament replay``: files people read, checked as files."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess

import pytest

from tournament.cli import main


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
    md = (out / "report.md").read_text()
    page = (out / "index.html").read_text()
    for heading in ("Pair tables", "Leaderboards", "Meta-game", "Planning time per step",
                    "Matches on the arena", "Configuration and software"):
        assert f"## {heading}" in md and heading in page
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


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed here "
                    "(apt-get install chromium); the HTML report is checked in a browser "
                    "only where it is")
def test_report_in_a_headless_browser(run_db, tmp_path):
    out = tmp_path / "rep"
    assert main(["report", "rep", "--db", str(run_db), "--out", str(out)]) == 0
    shot = tmp_path / "shot.png"
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}"]
    url = (out / "index.html").as_uri()
    # The DOM after scripts ran: every image decoded (naturalWidth > 0), no console errors.
    probe = tmp_path / "probe.html"
    probe.write_text(f"""<!DOCTYPE html><html><body><iframe id=f src="{url}"></iframe><script>
document.getElementById('f').onload = () => {{
  const imgs = [...document.getElementById('f').contentDocument.images];
  document.title = 'images ' + imgs.length + ' loaded ' + imgs.filter(i => i.complete &&
    i.naturalWidth > 0).length;
}};</script></body></html>""")
    dom = subprocess.run([CHROMIUM, *flags, "--allow-file-access-from-files",
                          "--virtual-time-budget=5000", "--enable-logging=stderr", "--v=0",
                          "--dump-dom", probe.as_uri()], capture_output=True, text=True,
                         timeout=120, check=False)
    title = re.search(r"<title>images (\d+) loaded (\d+)</title>", dom.stdout)
    assert title, dom.stdout[-2000:] + dom.stderr[-2000:]
    total, loaded = map(int, title.groups())
    assert total >= 5 and loaded == total
    assert "Uncaught" not in dom.stderr and "console error" not in dom.stderr.lower()
    subprocess.run([CHROMIUM, *flags, f"--screenshot={shot}", "--window-size=1280,2000",
                    url], capture_output=True, timeout=120, check=False)
    assert shot.stat().st_size > 20_000
