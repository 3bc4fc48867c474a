"""The meta-game: Nash equilibria by GLOP, alpha-rank, bootstrap intervals over seeds."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

import tournament.runs.metagame as metagame_module
from tournament.runs.metagame import (
    _alpha_masses,
    _glop,
    _glop_model,
    _groups,
    _highs,
    _nash,
    _nash_many,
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


def _merged(games: np.ndarray) -> tuple[tuple, tuple]:
    return _groups(np.moveaxis(games, 1, 0)), _groups(np.moveaxis(games, 2, 0))


def test_games_solved_together_are_in_the_equilibrium_each_has_alone(monkeypatch):
    """Resamples of one noisy game share supports: those met before are solved by their
    indifference equations, the others by the LPs, and every one is the game's equilibrium,
    the exact one where it is the only one (the LPs' to their slack)."""
    rng = np.random.default_rng(3)
    base = rng.random((5, 4)) * 2
    games = base + rng.normal(0, 0.05, size=(60, 5, 4))
    games[7] = games[8]  # and the same game twice
    solved: list[np.ndarray] = []
    lps = metagame_module._equilibrium
    monkeypatch.setattr(metagame_module, "_equilibrium", lambda g: solved.append(g) or lps(g))
    value, x, y = _nash_many(games, *_merged(games))
    assert 1 <= len(solved) < 10
    monkeypatch.undo()
    for i, game in enumerate(games):
        alone = _nash(game, *_merged(game[None]))
        assert value[i] == pytest.approx(alone[0], abs=1e-9)
        assert x[i] == pytest.approx(alone[1], abs=1e-3)
        assert y[i] == pytest.approx(alone[2], abs=1e-3)
        assert (game.T @ x[i] <= value[i] + 1e-8).all() and (game @ y[i] >= value[i] - 1e-8).all()
        assert x[i].sum() == pytest.approx(1) and y[i].sum() == pytest.approx(1)
    assert (x[7] == x[8]).all() and value[7] == value[8]


def test_a_degenerate_game_among_others_gets_the_lps_answer():
    """A game with a face of equilibria (two equal attackers, merged; and a tie the
    indifference equations cannot settle) is answered as ``_nash`` answers it alone."""
    payoff = np.array([[1.0, 0.0, 0.5], [1.0, 0.0, 0.6], [0.0, 1.0, 0.5], [2.0, 2.0, 2.0]])
    games = np.stack([payoff, np.vstack([RPS, RPS[:1]]) * 0.5, payoff])
    value, x, y = _nash_many(games, *_merged(games))
    for i in (0, 2):
        alone = _nash(payoff, *_merged(games))
        assert value[i] == alone[0] and (x[i] == alone[1]).all() and (y[i] == alone[2]).all()


def test_alpha_rank_of_many_games_at_once_is_each_games_own():
    rng = np.random.default_rng(5)
    games = rng.random((12, 3, 4)) * 2
    games[3] = 0.7  # every profile alike
    d, a = _alpha_masses(games)
    for i, game in enumerate(games):
        alone = alpha_rank(game)
        assert d[i] == pytest.approx(alone[0], abs=1e-12)
        assert a[i] == pytest.approx(alone[1], abs=1e-12)


def test_alpha_rank_of_many_large_games_builds_their_chains_a_block_at_a_time():
    """A bootstrap's 400 resamples of a 12 x 12 game: their chains together would take 66 MB
    an array, the games are taken a block of ``ALPHA_BLOCK`` entries (16 MB) at a time, with
    each game's masses as alone."""
    import tracemalloc

    rng = np.random.default_rng(9)
    games = rng.poisson(2.0, size=(400, 12, 12)) / 3.0
    tracemalloc.start()
    try:
        d, a = _alpha_masses(games)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 8 * metagame_module.ALPHA_BLOCK * 8, peak  # 8 arrays of a block's size
    for i in (0, 199, 399):
        alone = alpha_rank(games[i])
        assert d[i] == pytest.approx(alone[0], abs=1e-12)
        assert a[i] == pytest.approx(alone[1], abs=1e-12)
