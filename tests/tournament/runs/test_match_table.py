"""Matches as columns: labels coded in order of first appearance, groups kept in order."""

from __future__ import annotations

import numpy as np

from tournament.runs.match_table import (
    MatchTable,
    first_code_order,
    groups,
    play_fingerprint,
    play_key,
    sorted_codes,
    sorted_ints,
)


def rows():
    return [{"arena": a, "defender": d, "seed_index": s, "infiltrations": s, "status": "normal",
             "steps": 3, "interceptions": 0, "outcome": {"x": s % 2, "planning_mean_s": s}}
            for s, (a, d) in enumerate([("b", "y"), ("a", "x"), ("b", "y"), ("a", "z")])]


def test_codes_follow_first_appearance():
    table = MatchTable.of(rows())
    labels, codes = table.codes("arena")
    assert labels == ["b", "a"] and codes.tolist() == [0, 1, 0, 1]
    assert table.values("infiltrations").tolist() == [0.0, 1.0, 2.0, 3.0]
    assert MatchTable.of(table) is table


def test_groups_are_in_order_of_first_appearance_and_keep_their_rows_in_order():
    table = MatchTable.of(rows())
    keys, members = groups([table.codes("arena")[1], table.codes("defender")[1]])
    assert keys.tolist() == [[0, 0], [1, 1], [1, 2]]
    assert [m.tolist() for m in members] == [[0, 2], [1], [3]]
    keys, members = groups([table.codes("arena")[1]], np.array([3, 2, 1]))
    assert keys.tolist() == [[1], [0]] and [m.tolist() for m in members] == [[3, 1], [2]]


def test_code_helpers():
    distinct, index = first_code_order(np.array([7, 3, 7, 5]))
    assert distinct.tolist() == [7, 3, 5] and index.tolist() == [0, 1, 0, 2]
    labels, codes = sorted_codes(["b", "c", "a"], np.array([0, 1, 2, 0]))
    assert labels == ["a", "b", "c"] and codes.tolist() == [1, 2, 0, 1]
    values, index = sorted_ints(np.array([4, 2, 4]))
    assert values.tolist() == [2, 4] and index.tolist() == [1, 0, 1]


def test_the_fingerprint_ignores_planning_times_only():
    a, b, c, d = rows()
    assert play_fingerprint(a) == play_fingerprint({**a, "outcome": {"x": 0, "planning_x": 9}})
    assert play_fingerprint(a) != play_fingerprint(c)  # another score
    assert play_fingerprint(b) != play_fingerprint(d)
    assert play_key({**a, "fingerprint": 5}) == 5


def test_scored_columns_keep_their_arrays_and_codes_in_order_of_first_appearance():
    from tournament.runs.match_table import scored

    rows = [{"arena": "a", "defender": d, "seed_index": s, "status": status, "at_fault": fault,
             "infiltrations": 1, "interceptions": 0, "active": 2}
            for s, (d, status, fault) in enumerate([
                ("x", "error", None), ("y", "normal", None), ("x", "timeout", "defender"),
                ("z", "normal", None)])]
    by_rows = scored(rows)
    given = MatchTable.of(rows)
    columns = MatchTable({}, 4, codes={k: given.codes(k) for k in ("arena", "defender",
                                                                    "status", "at_fault")},
                         arrays={k: np.array([r[k] for r in rows]) for k in (
                             "seed_index", "infiltrations", "interceptions", "active")})
    by_columns = scored(columns)
    assert by_columns.size == by_rows.size == 3  # the tool's failure left out
    for key in ("defender", "status", "at_fault"):
        labels, codes = by_columns.codes(key)
        assert labels == by_rows.codes(key)[0] and codes.tolist() == by_rows.codes(key)[1].tolist()
        assert list(by_columns.column(key)) == [r[key] for r in by_rows.rows]
    assert by_columns.codes("defender")[0] == ["y", "x", "z"]
    for key in ("seed_index", "infiltrations", "active"):  # the defender's fault: forfeited
        assert by_columns.values(key).tolist() == by_rows.values(key).tolist()
    assert by_columns.values("infiltrations").tolist() == [1.0, 3.0, 1.0]
    assert by_columns.dicts() == [{k: r[k] for k in by_columns.dicts()[0]} for r in by_rows.rows]
