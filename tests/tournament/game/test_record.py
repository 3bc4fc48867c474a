"""A match record's JSON: the figures' texts the engine kept are spliced in, and the text is
``json.dumps``'s to the character."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from tournament import Decision, Observation, Strategy
from tournament.game.record import Figures, _one_path_figures, _path_figures, record_json
from tournament.play.engines import play_match


def _kept(figures: dict) -> Figures:
    return Figures(figures, json.dumps(figures))


def test_spliced_figures_read_as_json_dumps_writes_them():
    data = {"format": 1, "arena": "x\u00e9", "steps": 2,
            "figures": {"defender": [_kept({"solve_s": 0.1 + 0.2, "status": "ok"}), {}],
                        "attacker": []},
            "engine": "simple", "outcome": {"raw": {"active_attackers": 1}}}
    assert record_json(data) == json.dumps(data)
    assert '"figures": {"defender": [{"solve_s": 0.30000000000000004' in record_json(data)


def test_a_record_whose_figures_have_no_text_is_written_whole():
    for figures in ({"defender": [{"a": 1}]}, {"defender": ({"a": 1},)}, {}, None, []):
        data = {"format": 1, "figures": figures, "engine": "simple"}
        assert record_json(data) == json.dumps(data)
    assert record_json({"figures": {}}) == json.dumps({"figures": {}})


def test_a_played_match_writes_the_same_record_as_json_dumps():
    record = play_match("thesis-300", "lp-defense", "lp-attack", 3, max_steps=6)
    data = record.to_dict()
    steps = data["figures"]["defender"]
    assert steps and all(type(s) is dict and s["backend"] for s in steps)  # flat: no text kept
    assert record_json(data) == json.dumps(data) == record.to_json()
    again = pickle.loads(pickle.dumps(data))
    assert again == data and record_json(again) == json.dumps(data)


class _Nested(Strategy):
    """Stays, reporting nested figures."""

    name = "nested"

    def step(self, obs: Observation) -> Decision:
        """Stay; figures with a list."""
        return Decision(obs.own, {"per_unit": [1.5] * len(obs.own)})


def test_a_played_match_keeps_the_text_of_nested_figures():
    record = play_match("small", _Nested(), "stay", 3, max_steps=3)
    data = record.to_dict()
    steps = data["figures"]["defender"]
    assert steps and all(type(s) is Figures and s.json == json.dumps(s) for s in steps)
    assert record_json(data) == json.dumps(data) == record.to_json()


def test_both_teams_path_figures_are_each_teams_own():
    rng = np.random.default_rng(1)
    for case in range(400):
        steps, width = int(rng.integers(1, 120)), int(rng.integers(3, 30))
        teams = []
        for units in rng.integers(1, 6, size=2):  # one unit: numpy sums its column pairwise
            path = [rng.integers(0, width * width, units).tolist()]
            for _ in range(steps - 1):
                move = rng.integers(-1, 2, units) + width * rng.integers(-1, 2, units)
                path.append(np.clip(np.add(path[-1], move), 0, width * width - 1).tolist())
            teams.append(path)
        both = _path_figures(*teams, width)
        assert both == tuple(_one_path_figures(team, width) for team in teams), case
        assert all(len(lengths) == len(team[0]) for (lengths, _), team in zip(both, teams,
                                                                              strict=True))


def test_a_teams_ragged_positions_fail_in_the_shared_pass_as_in_its_own():
    # Joined row by row, [[0, 1], [2]] and [[10, 11], [12, 13, 14]] make rows of four: the
    # second defender's path would run through an attacker's sector, with no error.
    ragged, other = [[0, 1], [2]], [[10, 11], [12, 13, 14]]
    with pytest.raises(ValueError, match="inhomogeneous"):
        _one_path_figures(ragged, 5)
    for teams in ((ragged, other), (other, ragged)):
        with pytest.raises(ValueError, match="inhomogeneous"):
            _path_figures(*teams, 5)
