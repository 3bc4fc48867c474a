"""The meta-game: Nash equilibria by GLOP, alpha-rank, bootstrap intervals over seeds."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from tournament.runs.metagame import (
    _glop,
    _glop_model,
    _highs,
    _resampler,
    alpha_rank,
    best_responses,
    largest_equilibrium,
    metagame,
    nash,
    nash_support,
    payoff_tensor,
)

RPS = np.array([[0, 1, -1], [-1, 0, 1], [1, -1, 0]], dtype=float) + 1.0


def linprog_value(payoff: np.ndarray) -> float:
    """The game's value by HiGHS, written independently: min v, payoff.T x <= v."""
    rows, cols = payoff.shape
    res = linprog(np.r_[np.zeros(rows), 1.0],
                  A_ub=np.c_[payoff.T, -np.ones(cols)], b_ub=np.zeros(cols),
                  A_eq=np.r_[np.ones(rows), 0.0][None], b_eq=[1.0],
                  bounds=[(0, None)] * rows + [(None, None)], method="highs")
    return float(res.x[-1])


def test_rock_paper_scissors_is_uniform_with_value_one():
    value, x, y = nash(RPS)
    assert value == pytest.approx(1.0, abs=1e-9)
    assert x == pytest.approx(np.full(3, 1 / 3), abs=1e-9)
    assert y == pytest.approx(np.full(3, 1 / 3), abs=1e-9)


def test_a_dominant_pair_is_pure():
    value, x, y = nash(np.array([[1.0, 2.0], [0.5, 3.0]]))
    assert value == pytest.approx(2.0) and list(x) == [1.0, 0.0] and list(y) == [0.0, 1.0]


@pytest.mark.parametrize("seed", range(8))
def test_random_games_are_in_equilibrium_at_the_independent_value(seed):
    rng = np.random.default_rng(seed)
    payoff = rng.random((rng.integers(2, 7), rng.integers(2, 7))) * 3
    value, x, y = nash(payoff)
    assert value == pytest.approx(linprog_value(payoff), abs=1e-8)
    assert x.sum() == pytest.approx(1) and y.sum() == pytest.approx(1)
    assert (x >= 0).all() and (y >= 0).all()
    # No attacker gains against x, no defender saves against y.
    assert (payoff.T @ x <= value + 1e-7).all()
    assert (payoff @ y >= value - 1e-7).all()


def test_of_equal_strategies_the_weight_is_shared():
    payoff = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])  # the first two defenders alike
    _, x, _ = nash(payoff)
    assert x == pytest.approx([0.25, 0.25, 0.5], abs=1e-7)


def brute_alpha_rank(payoff, alpha=100.0, m=50):
    """alpha-rank written loop by loop from the paper's multi-population formulas."""
    n_d, n_a = payoff.shape
    profiles = [(d, a) for d in range(n_d) for a in range(n_a)]
    eta = 1 / ((n_d - 1) + (n_a - 1))
    c = np.zeros((len(profiles), len(profiles)))

    def rho(f_r, f_s):
        u = alpha * (f_r - f_s)
        if abs(u) < 1e-14:
            return 1 / m
        if m * u < -700:
            return 0.0
        return (1 - np.exp(-u)) / (1 - np.exp(-m * u))

    for i, (d, a) in enumerate(profiles):
        for j, (d2, a2) in enumerate(profiles):
            if d2 != d and a2 == a:
                c[i, j] = eta * rho(-payoff[d2, a], -payoff[d, a])
            elif a2 != a and d2 == d:
                c[i, j] = eta * rho(payoff[d, a2], payoff[d, a])
        c[i, i] = 1 - c[i].sum()
    vals, vecs = np.linalg.eig(c.T)
    pi = np.real(vecs[:, np.argmin(np.abs(vals - 1))])
    pi = (pi / pi.sum()).reshape(n_d, n_a)
    return pi.sum(axis=1), pi.sum(axis=0)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("alpha", [0.5, 5.0, 100.0])
def test_alpha_rank_agrees_with_the_formulas_written_out(seed, alpha):
    rng = np.random.default_rng(seed)
    payoff = rng.random((3, 4)) * 2
    d, a = alpha_rank(payoff, alpha=alpha)
    bd, ba = brute_alpha_rank(payoff, alpha=alpha)
    assert d == pytest.approx(bd, abs=1e-8) and a == pytest.approx(ba, abs=1e-8)
    assert d.sum() == pytest.approx(1) and a.sum() == pytest.approx(1)


def test_alpha_rank_of_rock_paper_scissors_is_uniform_and_a_dominant_strategy_wins():
    d, a = alpha_rank(RPS)
    assert d == pytest.approx(np.full(3, 1 / 3)) and a == pytest.approx(np.full(3, 1 / 3))
    d, a = alpha_rank(np.array([[0.0, 0.5], [1.0, 2.0]]))  # defender 0 and attacker 1 dominate
    assert d[0] > 0.99 and a[1] > 0.99


def matches_of(table: np.ndarray, seeds: int, noise: float = 0.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    return [{"arena": arena, "defender": f"d{d}", "attacker": f"a{a}", "seed_index": s,
             "infiltrations": float(table[d, a] + noise * rng.standard_normal())}
            for s in range(seeds) for d in range(table.shape[0]) for a in range(table.shape[1])
            for arena in ("x", "y")]


def test_the_payoff_tensor_sums_per_seed():
    t = payoff_tensor(matches_of(RPS, 3))
    assert t["sums"].shape == (3, 3, 3) and (t["counts"] == 2).all()
    assert t["defenders"] == ["d0", "d1", "d2"]
    assert (t["sums"][1] == 2 * RPS).all()


def test_a_game_that_never_varies_has_intervals_of_zero_width():
    game = metagame(matches_of(RPS, 5), rounds=50)
    assert game["value"] == {"mean": pytest.approx(1.0), "low": pytest.approx(1.0),
                             "high": pytest.approx(1.0)}
    weights = {e["strategy"]: e for e in game["nash"]["defenders"]}
    assert weights["d1"]["mean"] == pytest.approx(1 / 3)
    assert weights["d1"]["low"] == pytest.approx(weights["d1"]["high"])


def test_resamples_drawn_in_blocks_give_intervals_alike(monkeypatch):
    """Draws for many seeds come a block of rounds at a time (memory flat in the seeds); up
    to ``RESAMPLE_BLOCK`` draws it is one block, the stream of a single draw."""
    import tournament.runs.metagame as module

    matches = matches_of(RPS, 30, noise=0.5)
    whole = metagame(matches, rounds=200)
    monkeypatch.setattr(module, "RESAMPLE_BLOCK", 200 * 30)
    assert metagame(matches, rounds=200) == whole
    monkeypatch.setattr(module, "RESAMPLE_BLOCK", 7 * 30)  # blocks of 7 rounds
    blocks = metagame(matches, rounds=200)
    assert blocks["payoff"] == whole["payoff"]
    a, b = whole["value"], blocks["value"]
    assert a["mean"] == b["mean"] and b["low"] < b["mean"] < b["high"]
    assert abs((b["high"] - b["low"]) - (a["high"] - a["low"])) < 0.3 * (a["high"] - a["low"])


def test_noise_widens_the_intervals_and_they_cover_the_estimate():
    game = metagame(matches_of(RPS, 30, noise=0.5), rounds=100)
    v = game["value"]
    assert v["low"] < v["mean"] < v["high"] and v["high"] - v["low"] > 0.01
    for team in ("defenders", "attackers"):
        assert sum(e["mean"] for e in game["nash"][team]) == pytest.approx(1)
        assert sum(e["mean"] for e in game["alpharank"][team]) == pytest.approx(1)


def test_a_game_with_a_missing_pairing_is_not_solved():
    rows = [m for m in matches_of(RPS, 2) if (m["defender"], m["attacker"]) != ("d0", "a0")]
    assert metagame(rows) is None


def test_two_variants_that_played_the_same_matches_share_their_weight_in_every_resample():
    table = np.array([[1.0, 0.0], [0.0, 1.0]])
    rows = matches_of(table, 10, noise=0.3)
    rows += [{**m, "defender": "d0-copy"} for m in rows if m["defender"] == "d0"]
    game = metagame(rows, rounds=50)
    weights = {e.pop("strategy"): e for e in game["nash"]["defenders"]}
    assert weights["d0"] == weights["d0-copy"] and weights["d0"]["mean"] > 0
    assert sum(e["mean"] for e in weights.values()) == pytest.approx(1)


def test_the_support_of_all_equilibria_does_not_depend_on_the_order_of_the_strategies():
    # A degenerate game (value 0.5): the attacker may mix its first two strategies or play
    # its third alone, and a solver's one mixture is either; defender 1 is a best response
    # to the first but not to the third, so is in no equilibrium. The union of the supports
    # is the same in every order.
    payoff = np.array([[1.0, 0.0, 0.5], [1.0, 0.0, 0.6], [0.0, 1.0, 0.5], [2.0, 2.0, 2.0]])
    in_d, in_a = nash_support(payoff)
    assert list(in_d) == [True, False, True, False] and list(in_a) == [True, True, True]
    rng = np.random.default_rng(0)
    for _ in range(10):
        rows, cols = rng.permutation(4), rng.permutation(3)
        d, a = nash_support(payoff[np.ix_(rows, cols)])
        assert (d == in_d[rows]).all() and (a == in_a[cols]).all()
    x, y = largest_equilibrium(payoff)
    assert ((x > 0) == in_d).all() and ((y > 0) == in_a).all()
    assert np.isclose(np.max(x @ payoff), nash(payoff)[0])


def test_best_responses_within_a_resolution_take_in_the_near_misses():
    payoff = np.array([[1.0, 0.0], [0.0, 1.0], [0.55, 0.55]])  # value 0.5: row 2 misses by 0.05
    assert list(best_responses(payoff, 0.0)[0]) == [True, True, False]
    assert list(best_responses(payoff, 0.1)[0]) == [True, True, True]


def test_an_lp_glop_ends_abnormally_is_solved_by_highs_alike():
    # min -z0 - z1: z0 + z1 <= 1, z0 - z1 == 0, 0 <= z <= 1
    problem = (np.array([-1.0, -1.0]), np.array([[1.0, 1.0], [1.0, -1.0]]),
               np.array([-np.inf, 0.0]), np.array([1.0, 0.0]), np.zeros(2), np.ones(2))
    assert np.allclose(_highs(*problem, "ABNORMAL"), _glop(*problem))
    assert np.allclose(_glop(*problem), [0.5, 0.5])
    with pytest.raises(ArithmeticError, match="GLOP returned ABNORMAL and HiGHS"):
        _highs(np.zeros(1), np.array([[1.0]]), np.array([2.0]), np.array([2.0]),
               np.zeros(1), np.ones(1), "ABNORMAL")


def test_a_small_lp_set_entry_by_entry_is_the_model_of_the_sparse_matrix(monkeypatch):
    from ortools.linear_solver.python.model_builder_helper import to_mpmodel_proto

    import tournament.runs.metagame as module

    rng = np.random.default_rng(0)
    for rows, cols in ((1, 1), (3, 2), (5, 7)):
        matrix = rng.integers(-1, 2, size=(rows, cols)) * rng.random((rows, cols))  # zeros
        bounds = (rng.random(cols), np.full(rows, -np.inf), rng.random(rows), np.zeros(cols),
                  np.r_[np.ones(cols - 1), np.inf])
        small = to_mpmodel_proto(_glop_model(bounds[0], matrix, *bounds[1:]))
        monkeypatch.setattr(module, "SMALL_LP", 0)
        sparse = to_mpmodel_proto(_glop_model(bounds[0], matrix, *bounds[1:]))
        monkeypatch.undo()
        assert small == sparse
        assert sum(len(c.coefficient) for c in small.constraint) == rows * cols


@pytest.mark.parametrize("whole", [True, False])
def test_resampled_sums_are_the_draws_counted_times_each_seeds(whole):
    rng = np.random.default_rng(1)
    sums = rng.integers(0, 4, size=(50, 6)).astype(float)  # few kinds of seed: shared rows
    sums[::2] = sums[0]
    counts = rng.integers(1, 3, size=(50, 6)).astype(float)
    if not whole:
        sums += rng.random(sums.shape)
    draw = rng.integers(0, 50, size=(7, 50))
    times = np.array([np.bincount(d, minlength=50) for d in draw], dtype=float)
    got_sums, got_counts = _resampler(sums, counts)(draw)
    assert np.array_equal(got_sums, times @ sums) and np.array_equal(got_counts, times @ counts)
