"""``tournament bench``: the scaling runs and the report, in quick mode."""

from __future__ import annotations

import re

import numpy as np

from tournament.cli import main
from tournament.output.bench import _states, exponent, machine, square_arena


def test_exponent_of_a_power_law():
    rows = [{"x": x, "median_s": 3e-4 * x**1.5} for x in (10, 100, 1000)]
    assert abs(exponent(rows) - 1.5) < 1e-9


def test_states_are_comparable_across_sizes():
    for side in (20, 50):
        arena = square_arena(side)
        for obs in _states(arena, 3):
            d = arena.distances_from(obs.enemy)[:, arena.dz_centre]
            assert np.all(np.abs(d - 8) <= 1) and len(set(obs.enemy.tolist())) == 3
            assert not arena.dz_mask[obs.own].any()


def test_machine_description():
    info = machine()
    assert {"cpu", "cores", "memory", "python", "numpy", "ortools"} <= set(info)


def test_quick_bench_writes_its_report(tmp_path, capsys):
    out = tmp_path / "bench"
    assert main(["bench", "--quick", "--select", "test_engine_step or test_defense_step",
                 "--out", str(out)]) == 0
    md = (out / "report.md").read_text()
    assert "only the benchmarks `-k test_engine_step or test_defense_step` selects" in md
    assert "| glop |" in md and "| milp |" not in md  # selected, and quick leaves MILP out
    for heading in ("Planning step at thesis size", "Scaling", "Against sectors",
                    "Against horizon N_p", "Against units per side",
                    "Predictors, engine and tournament"):
        assert heading in md
    assert len(re.findall(r"Fitted exponent: glop -?\d+\.\d+, flow -?\d+\.\d+", md)) == 3
    assert "test_engine_step" in md and "cores" in md
    assert len(list((out / "figures").glob("*.png"))) >= 4


def test_a_selection_of_no_benchmark_is_an_error(tmp_path, capsys):
    assert main(["bench", "--quick", "--select", "no_such_benchmark",
                 "--out", str(tmp_path / "b")]) == 2
    assert "--select no_such_benchmark: selects no benchmark" in capsys.readouterr().err
