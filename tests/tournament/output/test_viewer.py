"""``tournament view``: the match viewer's page, its packed data, and the page in a browser."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest

from tournament.cli import main
from tournament.output.viewer import figure_label, figure_value, viewer_data, viewer_page


@pytest.fixture(scope="module")
def cornell_record(tmp_path_factory):
    """A Cornell-engine match with lag and lost messages, as ``play --json`` writes it."""
    path = tmp_path_factory.mktemp("view") / "cornell.json"
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["play", "thesis-300", "lp-defense", "scripted", "--json",
                     "--engine", "cornell:latency=0.5,drop=0.2"]) == 0
    path.write_text(out.getvalue())
    return path


def test_the_data_packs_every_position_and_the_cornell_extras(cornell_record, thesis):
    record = json.loads(cornell_record.read_text())
    data = viewer_data(thesis, record)
    d = np.frombuffer(base64.b64decode(data["defenders"]), dtype="<u2")
    assert d.reshape(record["steps"] + 1, -1).tolist() == record["defender_positions"]
    cells = np.frombuffer(base64.b64decode(data["arena"]["cells"]), dtype=np.uint8)
    assert set(np.flatnonzero(cells == 2).tolist()) == set(thesis.defense_zone)
    traj = data["trajectories"]
    assert traj["frames"] == record["steps"] * traj["substeps"] + 1
    assert data["messages"]["defender"]["state_dropped"] > 0  # lost messages, shown per team
    figures = data["figures"]["defender"]
    assert "LP build time" in figures["labels"] and len(figures["values"][0]) == record["steps"]
    page = viewer_page(thesis, record)
    assert "<script src" not in page and "http" not in page.split("rfv-data")[0]


def test_figure_labels_are_readable():
    assert figure_label("predict_s") == "prediction time"
    assert figure_label("my_own_s") == "my own time"
    assert figure_value("proven", 0) == "no" and figure_value("solve_s", 0.0012) == "1.200 ms"


def test_view_open_says_when_no_browser_opened_it(cornell_record, tmp_path, capsys,
                                                 monkeypatch):
    import json
    import webbrowser

    monkeypatch.setattr(webbrowser, "open", lambda address: False)  # a machine with no screen
    out = tmp_path / "m.html"
    assert main(["view", "--record", str(cornell_record), "--out", str(out), "--open",
                 "--json"]) == 0
    printed = capsys.readouterr()
    assert json.loads(printed.out) == {"path": str(out.resolve())}  # stdout stays JSON
    assert printed.err == f"no web browser found to open it: open {out.resolve().as_uri()} in one\n"


def test_view_writes_one_page_and_refuses_a_bad_out(cornell_record, tmp_path, capsys):
    out = tmp_path / "m.html"
    assert main(["view", "--record", str(cornell_record), "--out", str(out)]) == 0
    assert str(out) in capsys.readouterr().out and out.read_text().startswith("<!DOCTYPE html>")
    assert main(["view", "--record", str(cornell_record), "--out", str(tmp_path / "m.txt")]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["view"]) == 2 and "give a MATCH id or --record FILE" in capsys.readouterr().err


def test_the_viewer_in_a_browser_stands_units_where_the_record_says(cornell_record, tmp_path,
                                                                    browser):
    record = json.loads(cornell_record.read_text())
    page_file = tmp_path / "m.html"
    assert main(["view", "--record", str(cornell_record), "--out", str(page_file)]) == 0
    page = browser.page(page_file.as_uri())
    try:
        page.wait("window.viewer")
        assert page.js("window.viewer.steps") == record["steps"]
        for step in (0, 3, record["steps"]):
            assert page.js(f"window.viewer.step({step})") == step
            shown = page.js("window.viewer.positions()")
            assert page.js("document.querySelector('.rfv').dataset.step") == str(step)
            assert [u["sector"] for u in shown["defenders"]] == record["defender_positions"][step]
            assert [u["sector"] for u in shown["attackers"]] == record["attacker_positions"][step]
            assert [(u["row"], u["col"]) for u in shown["attackers"]] == [
                divmod(s, record["width"]) for s in record["attacker_positions"][step]]
        out = {e["attacker"]: e["kind"] for e in record["events"]}
        final = page.js("window.viewer.positions()")["attackers"]
        assert [u["state"] for u in final] == [
            {"interception": "intercepted", "infiltration": "infiltrated"}.get(
                out.get(i), "active") for i in range(len(final))]
        page.js("document.dispatchEvent(new KeyboardEvent('keydown', {key: 'Home'}))")
        assert page.js("window.viewer.current()") == 0
        page.js("document.dispatchEvent(new KeyboardEvent('keydown', {key: 'ArrowRight'}))")
        assert page.js("window.viewer.current()") == 1
        page.js("document.dispatchEvent(new KeyboardEvent('keydown', {key: 'End'}))")
        assert page.js("window.viewer.current()") == record["steps"]
        page.wait(f"location.hash === '#step={record['steps']}'")  # a link to the step
        page.js("window.viewer.step(0); window.viewer.setSpeed(32); window.viewer.play()")
        page.wait(f"!window.viewer.playing && window.viewer.current() === {record['steps']}")
        # The board is drawn: some of its pixels are the defenders' blue.
        assert page.js("""(() => { const c = document.querySelector('.rfv-canvas');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let n = 0; for (let i = 0; i < d.length; i += 4)
              if (d[i] < 60 && d[i + 2] > 180) n++; return n; })()""") > 20
    finally:
        page.close()
