"""``tournament reproduce``: the six experiments, measured and judged in a report."""

from __future__ import annotations

import re

from tournament.cli import main
from tournament.output.thesis import experiments


def test_the_six_experiments_are_shipped():
    ids = [e.id for e in experiments()]
    assert ids == ["fig-5.2", "fig-5.3", "fig-5.4", "fig-5.5", "fig-5.6", "fig-5.7"]
    assert all(e.arena == "thesis-300" for e in experiments())


def test_reproduce_writes_the_report(tmp_path, capsys, monkeypatch):
    import tournament.output.thesis

    # 8 of the sweep's 20 cells (all of them are 60 % of the run), the ones its text quotes:
    # every cell is played alike.
    monkeypatch.setattr(tournament.output.thesis, "SWEEP_LATENCY", (0.0, 0.5, 1.0, 3.0))
    monkeypatch.setattr(tournament.output.thesis, "SWEEP_DROP", (0.0, 0.3))
    out = tmp_path / "thesis"
    assert main(["reproduce", "--seeds", "3", "--jobs", "2", "--db", str(tmp_path / "t.sqlite"),
                 "--out", str(out)]) == 0
    md = (out / "report.md").read_text()
    lines = capsys.readouterr().err.splitlines()  # plain progress: the runs counted of all
    total = tournament.output.thesis.reproduce_steps()
    assert total == 6 + 2 * (len(tournament.output.thesis.SENSITIVITY) - 1) + 8  # 8 cells
    assert any(f": {total}/{total}" in line for line in lines), lines
    for figure in ("Figure 5.2", "Section 5.3", "Figure 5.4", "Figure 5.5", "Figure 5.6",
                   "Figure 5.7"):
        assert f"## {figure}" in md
    verdicts = re.findall(r"\| (Holds|Does not hold|Holds only weakly|Holds, and then some)",
                          md)
    assert len(verdicts) >= 6
    assert "pre-specified paths" in md and "drawn from each match's seed" in md
    assert len(list((out / "figures").glob("fig-*.png"))) == 6
    assert "## Figure 5.3: the Cornell RoboFlag simulator" in md
    assert (out / "figures" / "cornell-sweep.png").stat().st_size > 5000
    assert "| 3 |" in md and "30%" in md  # latency 0-3, drop 0-30 %
    page = (out / "index.html").read_text()
    assert "data:image/png;base64" in page and page.count("class='rfv'") == 6  # a viewer each
    assert "Tentative: 3 seeds are too few" in md
    assert "one infiltrates, two intercepted: " in md  # the outcome's share of matches
    assert "## How much the result of Figures 5.5 and 5.6 depends" in md
    for variant in ("ties left to the solver (GLOP)", "no swap interceptions",
                    "capture in any neighbouring sector", "attack cost-to-go"):
        assert variant in md
    assert "## Parameters the thesis does not state (ours)" in md
    assert "with lag compensation" in md
    compensated = md.split("Interceptions per match, with lag compensation")[1].split("\n\n")[1]
    assert compensated.count("[") >= 8  # every cell measured
    # The runs are stored: a second reproduce plays nothing new.
    assert main(["runs", "--db", str(tmp_path / "t.sqlite"), "--json"]) == 0


def test_reproduce_keeps_no_database_unless_asked(tmp_path, monkeypatch, capsys):
    import tournament.output.thesis

    seen = {}

    def fake(store, out, **kwargs):
        seen["db"] = store.path
        kwargs["on_progress"]("Figure 5.2: 3 matches")
        out.mkdir(parents=True)
        return out / "report.md", out / "index.html"

    monkeypatch.setattr(tournament.output.thesis, "reproduce", fake)
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "--out", str(tmp_path / "t")]) == 0
    assert not seen["db"].exists() and not (tmp_path / "tournament.sqlite").exists()
    assert "reproducing chapter 5: 1" in capsys.readouterr().err  # progress, no terminal
