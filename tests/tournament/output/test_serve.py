"""``tournament serve``: the pages of a results database, read-only, live in a browser."""

from __future__ import annotations

import threading
import urllib.request

import pytest

from tournament.cli import main
from tournament.errors import TournamentError
from tournament.output.serve import Site, make_server, url_of
from tournament.runs.store import Store


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    path = tmp_path_factory.mktemp("serve") / "s.sqlite"
    assert main(["run", "--defenders", "greedy", "stay", "--attackers", "drone", "--arenas",
                 "small", "--seeds", "2", "--jobs", "1", "--db", str(path), "--name", "web",
                 "--json"]) == 0
    return path


def files_of(path):
    return {p.name: p.read_bytes() for p in path.parent.iterdir() if p.name.startswith(path.name)}


def test_every_page_reads_the_database_and_never_writes_it(db):
    before = files_of(db)
    site = Site(db)
    pages = {
        "/": ["web", "4 / 4"],
        "/run/1": ["Best defender", "<code>greedy</code>", "At fault",
                   "Defenders (fewest infiltrations allowed first)", "Meta-game", "Game value",
                   "Pair tables", "Planning time per step", "[", "vs next"],
        "/matches/1?defender=stay": ["2 matches match the filters", "/match/"],
        "/compare/1?first=greedy&second=stay": ["greedy minus stay", "paired matches"],
        "/compare/1?first=greedy&second=drone": ["are not two strategies of one team"],
        "/match/1": ["rfv-data", "RoboFlagViewer", "matches of run 1"],
        "/api/state": ['"last": 4', '"name": "web"'],
    }
    for target, expected in pages.items():
        response = site.respond(target)
        text = response.body.decode()
        assert response.status == 200, target
        for part in expected:
            assert part in text, (target, part)
    assert site.respond("/run/1?partial=1").body.decode().startswith("<h1>Run web</h1>")
    for target in ("/nope", "/run/9", "/match/999", "/run/x", "/../etc/passwd"):
        assert site.respond(target).status == 404, target
    after = files_of(db)
    assert after[db.name] == before[db.name]  # not a byte written
    # Only SQLite's own side files of a WAL database may appear beside it (a reader of one
    # maps its index, -shm), and no page of it is logged (-wal empty).
    assert set(after) <= {db.name, f"{db.name}-shm", f"{db.name}-wal"}
    assert not after.get(f"{db.name}-wal")


def test_serve_makes_no_database_and_refuses_a_foreign_host(tmp_path, db, capsys):
    missing = tmp_path / "none.sqlite"
    with pytest.raises(TournamentError, match="no such results database"):
        Site(missing)
    assert main(["serve", str(missing), "--port", "0"]) == 2 and not missing.exists()
    server = make_server(db, port=0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        url = url_of(server)
        assert url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(url + "run/1") as reply:
            assert reply.status == 200 and "default-src 'none'" in reply.headers[
                "Content-Security-Policy"]
        request = urllib.request.Request(url, headers={"Host": "evil.example"})
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(request)
        assert refused.value.code == 421
        with pytest.raises(urllib.error.HTTPError) as posted:
            urllib.request.urlopen(urllib.request.Request(url, data=b"x", method="POST"))
        assert posted.value.code == 501
    finally:
        server.shutdown()
        server.server_close()


def test_the_live_page_shows_a_match_stored_after_it_was_opened(db, tmp_path, browser):
    live = tmp_path / "live.sqlite"
    live.write_bytes(db.read_bytes())
    server = make_server(live, port=0, poll=0.2)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    page = browser.page(url_of(server) + "matches/1")
    try:
        page.wait("document.getElementById('live').textContent.startsWith('live')")
        assert page.js("document.querySelectorAll('main tbody tr').length") == 4
        with Store(live) as store:  # a run going on: one more match stored
            row = next(store.matches(1, records=True))
            row.update(seed_index=7, status="timeout", at_fault="attacker")
            assert store.add_match(1, row)
            new = store.db.execute("SELECT MAX(id) FROM matches").fetchone()[0]
        page.wait(f"document.querySelector(\"a[href='/match/{new}']\")", timeout=10)
        assert page.js("document.querySelectorAll('main tbody tr').length") == 5
        page.js(f"document.querySelector(\"a[href='/match/{new}']\").click()")
        page.wait("window.viewer && window.viewer.steps >= 1")
        assert page.js("window.viewer.positions(0)")["defenders"][0]["sector"] == (
            row["record"]["defender_positions"][0][0])
        run_page = Site(live).respond("/run/1").body.decode()
        assert "<code>drone (attacker)</code> in 1 matches" in run_page
    finally:
        page.close()
        server.shutdown()
        server.server_close()


def test_view_of_a_stored_match_writes_match_id_html_here(db, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["view", "2", "--db", str(db)]) == 0
    assert "match-2.html" in capsys.readouterr().out
    page = (tmp_path / "match-2.html").read_text()
    assert "match 2: " in page and "rfv-data" in page
