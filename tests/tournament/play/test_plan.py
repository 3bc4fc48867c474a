"""``tournament plan``: one planning step from a state file."""

from __future__ import annotations

import json

import pytest

from tournament.cli import main


def write(tmp_path, data, name="state.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return str(path)


def test_plan_json_gives_moves_objective_and_figures(tmp_path, capsys):
    state = write(tmp_path, {"defenders": [110, 190, 148], "attackers": [0, 19, 299],
                             "attackers_prev": [1, 18, 298]})
    assert main(["plan", "thesis-300", "lp-defense", "--state", state, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"moves", "objective", "build_s", "solve_s", "variables", "constraints",
                        "integral", "status"}
    assert len(out["moves"]) == 3 and out["objective"] < 0 and out["status"] == "optimal"
    assert out["integral"] is True
    figures = out["figures"]
    assert out["variables"] > 0 or (figures["proven"] == 1 and figures["backend"] == "bound")


def test_plan_backends_agree(tmp_path, capsys):
    state = write(tmp_path, {"defenders": [110, 190, 148], "attackers": [44, 55, 255]})
    objectives = {}
    for backend in ("glop", "highs", "flow", "milp"):
        assert main(["plan", "thesis-300", f"lp-defense:backend={backend}", "--state", state,
                     "--json"]) == 0
        objectives[backend] = json.loads(capsys.readouterr().out)["objective"]
    assert objectives["glop"] < 0
    for value in objectives.values():  # moves may differ on ties; the optimum may not
        assert value == pytest.approx(objectives["glop"], rel=1e-6)


def test_plan_for_people_and_for_attackers(tmp_path, capsys):
    state = write(tmp_path, {"defenders": [110, 190, 148], "attackers": [44, 55, 255]})
    assert main(["plan", "thesis-300", "lp-attack", "--state", state]) == 0
    out = capsys.readouterr().out
    assert "attacker step" in out and "objective" in out
    assert "planning time" in out and "_s " not in out  # readable labels, not raw keys


@pytest.mark.parametrize(("data", "message"), [
    ("{", "is not valid JSON"),
    ([1, 2], "must hold a JSON object"),
    ({"defenders": [1]}, "attackers: is missing"),
    ({"defenders": [1], "attackers": [2], "speed": 1}, "speed: unknown key"),
    ({"defenders": [1], "attackers": ["x"]}, "attackers[0]: must be a sector id or [row, col]"),
    ({"defenders": [1], "attackers": [[15, 0]]}, "attackers[0]: [15, 0] is off the 20 x 15 grid"),
    ({"defenders": [1], "attackers": [999]}, "attackers[0]: sector 999 is off the grid"),
    ({"defenders": [150], "attackers": [2]}, "defenders: sector 150 is in the defense zone"),
    ({"defenders": [1, 1], "attackers": [2]}, "two units in one sector"),
    ({"defenders": [1], "attackers": [1]}, "share a sector"),
    ({"defenders": [1], "attackers": [2], "attackers_prev": [2, 3]}, "1 attackers"),
    ({"defenders": [1], "attackers": [2], "attackers_prev": [200]}, "not one move"),
])
def test_bad_state_files(tmp_path, capsys, data, message):
    state = write(tmp_path, data)
    assert main(["plan", "thesis-300", "lp-defense", "--state", state]) == 2
    err = capsys.readouterr().err
    assert message in err and "state.json" in err


def test_missing_state_file(capsys):
    assert main(["plan", "thesis-300", "lp-defense", "--state", "nope.json"]) == 2
    assert "nope.json: no such state file" in capsys.readouterr().err


def test_state_sectors_may_be_rows_and_columns(tmp_path, capsys):
    state = tmp_path / "s.json"
    state.write_text(json.dumps({"defenders": [[5, 10], 113, [9, 10]], "attackers": [[0, 0]]}))
    assert main(["plan", "thesis-300", "greedy", "--state", str(state), "--json"]) == 0
    moves = json.loads(capsys.readouterr().out)["moves"]
    assert len(moves) == 3


def test_a_strategy_granted_the_oracle_is_refused_for_it_has_no_enemy_script(tmp_path, capsys):
    state = write(tmp_path, {"defenders": [110, 190, 148], "attackers": [0, 19, 299]})
    assert main(["plan", "thesis-300", 'lp-defense:predictor="known-path",oracle=true',
                 "--state", state]) == 2
    err = capsys.readouterr().err
    assert ("oracle=true grants the enemy's script, and a single step from a state file has no "
            "enemy script to grant") in err
    assert "Traceback" not in err and 'File "' not in err
