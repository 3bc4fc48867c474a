"""Rounding u*[0] (section 4.3.5) on synthetic fractional flows."""

from __future__ import annotations

import numpy as np

from tournament.planning.rounding import is_integral, round_first_move

# A toy arc list: sector 0 -> 1, 0 -> 2, 3 -> 2, 3 -> 4, 5 -> 6.
SRC = np.array([0, 0, 3, 3, 5])
DST = np.array([1, 2, 2, 4, 6])
SCORE = np.zeros(10)


def test_moves_along_the_largest_outflow_when_it_beats_staying():
    u = np.array([0.5, 0.3, 0, 0, 0])  # stays 0.2 < 0.5
    assert round_first_move(np.array([0]), SRC, DST, [u], np.array([0]), SCORE).tolist() == [1]


def test_stays_when_staying_is_larger():
    u = np.array([0.3, 0.2, 0, 0, 0])  # stays 0.5 > 0.3
    assert round_first_move(np.array([0]), SRC, DST, [u], np.array([0]), SCORE).tolist() == [0]


def test_a_tie_with_staying_moves_as_in_4_3_5():
    u = np.array([0.5, 0.0, 0, 0, 0])  # stays 0.5 = 0.5: (a) applies (>=)
    assert round_first_move(np.array([0]), SRC, DST, [u], np.array([0]), SCORE).tolist() == [1]


def test_tie_between_arcs_goes_to_the_higher_score_then_the_lower_id():
    u = np.array([0.4, 0.4, 0, 0, 0])
    score = SCORE.copy()
    score[2] = 1.0
    assert round_first_move(np.array([0]), SRC, DST, [u], np.array([0]), score).tolist() == [2]
    assert round_first_move(np.array([0]), SRC, DST, [u], np.array([0]), SCORE).tolist() == [1]


def test_clash_goes_to_the_larger_flow_and_the_other_takes_its_next_option():
    u = np.array([0.1, 0.6, 0.7, 0.3, 0])  # both want sector 2
    out = round_first_move(np.array([0, 3]), SRC, DST, [u], np.array([0, 0]), SCORE)
    assert out.tolist() == [0, 2]  # unit 1 (0.7) keeps 2; unit 0's next option: stay (0.3)
    assert len(set(out.tolist())) == 2


def test_per_unit_flows_are_read_per_type():
    u0 = np.array([1.0, 0, 0, 0, 0])
    u1 = np.array([0, 0, 0, 1.0, 0])
    out = round_first_move(np.array([0, 3]), SRC, DST, [u0, u1], np.array([0, 1]), SCORE)
    assert out.tolist() == [1, 4]


def test_integral_flows_into_one_sector_follow_the_general_rule():
    """Two per-unit plans of flow 1 into sector 2: the lower unit keeps it (equal worth) and
    the other takes its next option, its other arc (a move before staying)."""
    u0 = np.array([0, 1.0, 0, 0, 0])
    u1 = np.array([0, 0, 1.0, 0, 0])
    out = round_first_move(np.array([0, 3]), SRC, DST, [u0, u1], np.array([0, 1]), SCORE)
    assert out.tolist() == [2, 4]


def test_integral_flows_give_the_same_moves_as_slightly_fractional_ones():
    """Flows within the integrality tolerance of 0/1, into different sectors (as x <= 1
    makes them), round as exact ones do, whichever path the rounding takes (the shortcut for
    integral flows, or the ranking)."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        plan = rng.integers(0, 3, size=3)  # unit at 0, 3, 5: stay, or its first/second arc
        u = np.zeros(5)
        for unit, arcs in enumerate(([0, 1], [2, 3], [4])):
            if plan[unit] and plan[unit] <= len(arcs):
                u[arcs[plan[unit] - 1]] = 1.0
        if u[1] and u[2]:
            continue  # both into sector 2: x[1] <= 1 forbids it
        noisy = np.clip(u + rng.uniform(-1e-11, 1e-11, 5), 0, None)
        exact = round_first_move(np.array([0, 3, 5]), SRC, DST, [u], np.zeros(3, int), SCORE)
        assert len(set(exact.tolist())) == 3
        # within the tolerance (the shortcut), and just outside it (the ranking)
        for flows in (noisy, u * (1 - 1e-6)):
            assert exact.tolist() == round_first_move(np.array([0, 3, 5]), SRC, DST, [flows],
                                                      np.zeros(3, int), SCORE).tolist()


def test_random_fractional_flows_never_clash():
    rng = np.random.default_rng(0)
    for _ in range(200):
        u = rng.random(5) * 0.5
        out = round_first_move(np.array([0, 3, 5]), SRC, DST, [u], np.zeros(3, int), SCORE)
        assert len(set(out.tolist())) == 3


def test_is_integral():
    assert is_integral(np.array([0.0, 1.0, 1e-12])) and not is_integral(np.array([0.5]))


def test_sparse_flows_round_as_dense_ones():
    """u*[0] as (arc, flow) pairs, as the backends give it, takes the shortcut for integral
    flows; every plan, clashing, noisy or fractional, rounds as its dense form does."""
    rng = np.random.default_rng(2)
    positions = np.array([0, 3, 5])
    for _ in range(300):
        kind = rng.integers(3)
        if kind == 0:  # integral, possibly both into sector 2
            u = np.zeros(5)
            u[rng.choice(5, size=rng.integers(0, 3), replace=False)] = 1.0
            u[0] = 0.0 if u[1] else u[0]  # one arc per unit at most
            u[2] = 0.0 if u[3] else u[2]
        elif kind == 1:  # integral within the tolerance
            u = np.clip(np.round(rng.random(5)) + rng.uniform(-1e-11, 1e-11, 5), 0, None)
            u[0] = 0.0 if u[1] > 0.5 else u[0]
            u[2] = 0.0 if u[3] > 0.5 else u[2]
        else:
            u = rng.random(5) * 0.5
        arcs = np.flatnonzero(u)
        dense = round_first_move(positions, SRC, DST, [u], np.zeros(3, int), SCORE)
        sparse = round_first_move(positions, SRC, DST, [(arcs, u[arcs])], np.zeros(3, int),
                                  SCORE)
        assert dense.tolist() == sparse.tolist(), u
