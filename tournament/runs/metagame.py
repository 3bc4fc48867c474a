"""The meta-game of a run: defenders against attackers as a two-player zero-sum matrix game
whose payoff is the mean number of infiltrations per match (the attacker's gain, the
defender's loss), with every arena of the run pooled.

Two views of it, each with 95 % bootstrap intervals from resampling seeds (all matches of a
seed index stay together, as in ``tournament.runs.summary``):

- Nash equilibrium: the game's value and a mixture of defenders and one of attackers that
  guarantee it, solved as LPs with GLOP. The value is unique, the mixtures need not be, so
  the choice is not left to the solver: strategies with equal payoffs share their weight
  equally, and of the remaining equilibrium mixtures the one with the smallest largest weight
  is reported (a second GLOP LP).
- alpha-rank (Omidshafiei et al. 2019, the multi-population model): the stationary
  distribution of an evolutionary process in which one population at a time adopts a rogue
  strategy with its fixation probability. Unlike the Nash mixture it is unique and ranks every
  strategy, also those outside the equilibrium's support; Nash averaging was not chosen
  because in a two-player zero-sum game it rates every strategy in the support the same.
  Population size ``m`` 50 and selection intensity ``alpha`` 100 (payoff in infiltrations per
  match) are OpenSpiel's defaults.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from functools import cache
from typing import Any

import numpy as np

from tournament.runs.match_table import MatchTable, scored, sorted_codes, sorted_ints

META_BOOTSTRAP = 400
"""Bootstrap resamples for the meta-game's intervals (each an equilibrium and an alpha-rank;
the equilibrium by LPs unless a support met before gives it, ``_nash_many``)."""
RESAMPLE_BLOCK = 1_000_000
"""Seed draws made at once for those resamples (a block of rounds, 8 bytes a draw); runs of
up to this many rounds x seeds draw in one block, the stream of a single draw."""
ALPHA = 100.0
"""alpha-rank's selection intensity, per infiltration per match."""
POPULATION = 50
"""alpha-rank's population size ``m``."""
_SLACK = 1e-9
"""How far from the value (times max(1, |payoff|)) a mixture may be and count as optimal."""


def payoff_tensor(matches: MatchTable | Iterable[dict[str, Any]]) -> dict[str, Any]:
    """Per seed index: the sums and counts of infiltrations of each defender x attacker
    (arrays (seeds, defenders, attackers)), with the names along each axis."""
    table = scored(matches)
    defenders, d = sorted_codes(*table.codes("defender"))
    attackers, a = sorted_codes(*table.codes("attacker"))
    seeds, s = sorted_ints(table.seeds())
    shape = (len(seeds), len(defenders), len(attackers))
    flat = (s * shape[1] + d) * shape[2] + a
    size = int(np.prod(shape))
    sums = np.bincount(flat, weights=table.values("infiltrations"),
                       minlength=size).reshape(shape)
    counts = np.bincount(flat, minlength=size).reshape(shape).astype(np.float64)
    return {"defenders": defenders, "attackers": attackers, "seeds": seeds.tolist(),
            "sums": sums, "counts": counts}


GLOP_PARAMETERS = ("use_dual_simplex: true, use_preprocessing: false, "
                   "primal_feasibility_tolerance: 1e-10, dual_feasibility_tolerance: 1e-10")
"""Presolve off (it halves the time of these tiny LPs) and tolerances tightened from 1e-8:
the value is exact to about 1e-9. The weights of the second LP (the smallest largest weight
among mixtures within ``_SLACK`` of the value) may stray from an exact equilibrium by up to
about 1e-4 where a strategy falls short of the value by little (its slack buys weight
there)."""
_WEIGHT_FLOOR = 1e-7
"""Weights below this are reported as 0 (they are the solver's tolerance, not strategy)."""
_MARGIN = 1e-7
"""``_on_support``'s least weight in a support, and least shortfall outside it (times
max(1, |payoff|)): a hundred times the slack the LPs allow."""
_CONDITION = 1e8
"""The largest condition number of the indifference equations ``_on_support`` solves."""
ALPHA_BLOCK = 1 << 21
"""Entries of alpha-rank's chains (profiles squared, per game) built at once by
``_alpha_masses`` (16 MB an array): games beyond it are taken a block at a time, so that a
bootstrap of a large game (40 x 40 strategies: 1600 profiles) needs no gigabytes."""


SMALL_LP = 256
"""Entries of a constraint matrix up to which ``_glop`` sets them one by one, which spares
loading SciPy (a tenth of a second or more) for the bootstrap's tiny LPs; above it they go
in as one sparse matrix. Both build the same model, zeros included."""


@cache
def _dense_pattern(rows: int, cols: int) -> Any:
    """A CSR matrix with every entry of a rows x cols matrix stored, its values to be set:
    scipy's constructor checks cost more than GLOP's solve of these tiny LPs."""
    import scipy.sparse as sp

    return sp.csr_matrix((np.zeros(rows * cols), np.tile(np.arange(cols), rows),
                          np.arange(0, rows * cols + 1, cols)), shape=(rows, cols))


def _glop_model(objective: np.ndarray, matrix: np.ndarray, row_lb: np.ndarray,
                row_ub: np.ndarray, var_lb: np.ndarray, var_ub: np.ndarray) -> Any:
    """``_glop``'s LP as OR-Tools' model: every entry of ``matrix`` a coefficient, zeros too,
    row by row (as ``fill_model_from_sparse_data`` stores a dense pattern)."""
    from ortools.linear_solver.python import model_builder_helper as mbh

    model = mbh.ModelBuilderHelper()
    if matrix.size > SMALL_LP:
        sparse = _dense_pattern(*matrix.shape)
        sparse.data[:] = matrix.ravel()
        model.fill_model_from_sparse_data(  # OR-Tools' stubs misname the array type
            var_lb, var_ub, objective, row_lb, row_ub, sparse)  # type: ignore[arg-type]
        return model
    for j, (low, high, cost) in enumerate(zip(var_lb.tolist(), var_ub.tolist(),
                                              objective.tolist(), strict=True)):
        model.add_var()
        model.set_var_lower_bound(j, low)
        model.set_var_upper_bound(j, high)
        model.set_var_objective_coefficient(j, cost)
    for i, (low, high, row) in enumerate(zip(row_lb.tolist(), row_ub.tolist(),
                                             matrix.tolist(), strict=True)):
        model.add_linear_constraint()
        model.set_constraint_lower_bound(i, low)
        model.set_constraint_upper_bound(i, high)
        for j, value in enumerate(row):
            model.set_constraint_coefficient(i, j, value)  # unlike add_term, keeps a zero
    return model


def _glop(objective: np.ndarray, matrix: np.ndarray, row_lb: np.ndarray, row_ub: np.ndarray,
          var_lb: np.ndarray, var_ub: np.ndarray, parameters: str = GLOP_PARAMETERS
          ) -> np.ndarray:
    """Minimise ``objective @ z`` subject to ``row_lb <= matrix @ z <= row_ub`` (``matrix``
    dense and small) and the variable bounds, with GLOP; returns z."""
    from ortools.linear_solver.python import model_builder_helper as mbh

    model = _glop_model(objective, matrix, row_lb, row_ub, var_lb, var_ub)
    solver = mbh.ModelSolverHelper("glop")
    solver.set_solver_specific_parameters(parameters)
    solver.solve(model)
    if solver.status() != mbh.SolveStatus.OPTIMAL:
        return _highs(objective, matrix, row_lb, row_ub, var_lb, var_ub, solver.status().name)
    return np.asarray(solver.variable_values())


def _highs(objective: np.ndarray, matrix: np.ndarray, row_lb: np.ndarray, row_ub: np.ndarray,
           var_lb: np.ndarray, var_ub: np.ndarray, status: str) -> np.ndarray:
    """``_glop``'s LP solved by SciPy's HiGHS instead, for the rare matrix GLOP's simplex
    ends abnormally on (``status``: what GLOP returned)."""
    from scipy.optimize import linprog

    equal = row_lb == row_ub
    upper, lower = np.isfinite(row_ub) & ~equal, np.isfinite(row_lb) & ~equal
    result = linprog(objective, A_ub=np.vstack([matrix[upper], -matrix[lower]]),
                     b_ub=np.concatenate([row_ub[upper], -row_lb[lower]]),
                     A_eq=matrix[equal] if equal.any() else None,
                     b_eq=row_ub[equal] if equal.any() else None,
                     bounds=np.column_stack([var_lb, var_ub]), method="highs")
    if result.status != 0:
        raise ArithmeticError(f"GLOP returned {status} and HiGHS {result.message!r} on a "
                              "matrix game")
    return np.asarray(result.x)


def _row_player(payoff: np.ndarray, value: float | None = None) -> tuple[float, np.ndarray]:
    """The value of the game in which the row player, mixing over rows, minimises the largest
    column payoff (unless given); and of the optimal mixtures the one with the smallest
    largest weight."""
    rows, cols = payoff.shape
    inf = np.inf
    matrix = np.zeros((cols + 1 + rows, rows + 1))
    matrix[:cols, :rows] = payoff.T
    matrix[cols, :rows] = 1.0
    objective = np.zeros(rows + 1)
    objective[rows] = 1.0
    var_lb, var_ub = np.zeros(rows + 1), np.ones(rows + 1)
    if value is None:
        # min v : payoff.T @ x - v <= 0, sum x = 1, x >= 0
        matrix[:cols, rows] = -1.0
        var_lb[rows], var_ub[rows] = -inf, inf
        lb = np.full(cols + 1, -inf)
        ub = np.zeros(cols + 1)
        lb[cols] = ub[cols] = 1.0
        z = _glop(objective, matrix[: cols + 1], lb, ub, var_lb, var_ub)
        value = float(np.max(payoff.T @ z[:rows]))
        matrix[:cols, rows] = 0.0
        var_lb[rows], var_ub[rows] = 0.0, inf
    else:
        var_ub[rows] = inf
    # min t : payoff.T @ x <= value + slack, x - t <= 0, sum x = 1
    slack = _SLACK * max(1.0, float(np.abs(payoff).max()))
    matrix[cols + 1:, :rows] = np.eye(rows)
    matrix[cols + 1:, rows] = -1.0
    lb = np.full(cols + 1 + rows, -inf)
    ub = np.zeros(cols + 1 + rows)
    ub[:cols] = value + slack
    lb[cols] = ub[cols] = 1.0
    z = _glop(objective, matrix, lb, ub, var_lb, var_ub)
    x = np.where(z[:rows] < _WEIGHT_FLOOR, 0.0, z[:rows])
    return value, x / x.sum()


def _groups(table: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Of the rows of ``table``: the first of each set of equal rows (in order), each row's
    set, and each set's size. Rows are strategies, few, but long (every seed's payoffs):
    compared pairwise, which beats sorting them."""
    flat = table.reshape(len(table), -1)
    group = np.full(len(flat), -1, dtype=np.int64)
    first: list[int] = []
    for i in range(len(flat)):
        if group[i] >= 0:
            continue
        group[i] = len(first)
        rest = np.flatnonzero(group[i + 1:] < 0) + i + 1
        group[rest[(flat[rest] == flat[i]).all(axis=1)]] = len(first)
        first.append(i)
    return np.array(first, dtype=np.int64), group, np.bincount(group)


def _equilibrium(game: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(value, x, y) of a game whose equal strategies are merged, by two GLOP LPs a team."""
    value, x = _row_player(game)
    _, y = _row_player(-game.T, -value)  # the attacker minimises minus its gain
    return value, x, y


def _nash(payoff: np.ndarray, rows: tuple, cols: tuple) -> tuple[float, np.ndarray, np.ndarray]:
    keep_r, group_r, size_r = rows
    keep_c, group_c, size_c = cols
    value, x, y = _equilibrium(payoff[np.ix_(keep_r, keep_c)])
    return value, x[group_r] / size_r[group_r], y[group_c] / size_c[group_c]


def _nash_many(payoffs: np.ndarray, rows: tuple, cols: tuple
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_nash`` of each of ``payoffs`` (games, defenders, attackers), alike games at once:
    a game's LPs are solved only where no support already met has its one equilibrium
    (``_on_support``)."""
    keep_r, group_r, size_r = rows
    keep_c, group_c, size_c = cols
    games = payoffs[:, keep_r][:, :, keep_c]
    value = np.empty(len(games))
    x, y = np.empty(games.shape[:2]), np.empty((len(games), games.shape[2]))
    pending, tried = np.arange(len(games)), set()
    while len(pending):
        first, pending = pending[0], pending[1:]
        value[first], x[first], y[first] = _equilibrium(games[first])
        support = (x[first] > 0, y[first] > 0)
        key = (support[0].tobytes(), support[1].tobytes())
        if len(pending) and key not in tried:
            tried.add(key)
            found, v, xs, ys = _on_support(games[pending], *support)
            value[pending[found]], x[pending[found]], y[pending[found]] = v, xs, ys
            pending = pending[~found]
    return value, x[:, group_r] / size_r[group_r], y[:, group_c] / size_c[group_c]


def _on_support(games: np.ndarray, in_x: np.ndarray, in_y: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Which ``games`` (n, rows, cols) have an equilibrium on the supports ``in_x``, ``in_y``
    that is their only one, and its value, x and y (for those games only).

    On supports of equal size the indifference equations give x and y. If every weight is
    positive, every strategy outside the supports falls short of the value and the square
    block is regular, every optimal x has the support of x (the strict shortfalls against the
    full y) and solves the same regular equations, so the equilibrium is the only one (by
    ``_MARGIN``). The LPs return it too, but for their slack: their weights may stray from it
    by up to about 1e-4 (``GLOP_PARAMETERS``); these are exact."""
    n, p = len(games), int(in_x.sum())
    none = np.zeros(n, dtype=bool)
    if p == 0 or p != int(in_y.sum()):
        return none, np.empty(0), np.empty((0, games.shape[1])), np.empty((0, games.shape[2]))
    block = games[:, in_x][:, :, in_y]
    system = np.zeros((n, 2, p + 1, p + 1))
    system[:, 0, :p, :p] = block.transpose(0, 2, 1)  # x: block.T @ x = v, sum x = 1
    system[:, 1, :p, :p] = block  # y: block @ y = v, sum y = 1
    system[:, :, :p, p] = -1.0
    system[:, :, p, :p] = 1.0
    regular = (np.linalg.cond(system) < _CONDITION).all(axis=1)
    rhs = np.zeros((int(regular.sum()), 2, p + 1, 1))
    rhs[:, :, p] = 1.0
    solved = np.linalg.solve(system[regular], rhs)[..., 0]
    games = games[regular]
    x, y = np.zeros(games.shape[:2]), np.zeros((len(games), games.shape[2]))
    x[:, in_x], y[:, in_y] = solved[:, 0, :p], solved[:, 1, :p]
    value = solved[:, 0, p]
    margin = _MARGIN * np.maximum(1.0, np.abs(games).max(axis=(1, 2)))
    gains = np.einsum("nrc,nr->nc", games, x)  # each attacker's against x
    losses = np.einsum("nrc,nc->nr", games, y)  # each defender's against y
    v = value[:, None]
    unique = ((x[:, in_x] >= _MARGIN).all(axis=1) & (y[:, in_y] >= _MARGIN).all(axis=1)
              & (np.abs(solved[:, 1, p] - value) <= margin)
              & (np.abs(gains[:, in_y] - v) <= margin[:, None]).all(axis=1)
              & (gains[:, ~in_y] <= v - margin[:, None]).all(axis=1)
              & (np.abs(losses[:, in_x] - v) <= margin[:, None]).all(axis=1)
              & (losses[:, ~in_x] >= v + margin[:, None]).all(axis=1))
    found = none.copy()
    found[np.flatnonzero(regular)[unique]] = True
    return found, value[unique], x[unique], y[unique]


def nash(payoff: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(value, defender mixture, attacker mixture) of the zero-sum game in which the
    defender (rows) pays ``payoff[d, a]`` to the attacker (columns).

    Strategies with equal payoffs (say two variants that played identical matches) are merged
    and share their weight equally; of the remaining equilibria, each side's is the one with
    the smallest largest weight."""
    payoff = np.asarray(payoff, dtype=np.float64)
    return _nash(payoff, _groups(payoff), _groups(payoff.T))


def nash_support(payoff: np.ndarray, value: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Each team's strategies that have weight in some Nash equilibrium of the zero-sum game
    ``payoff`` (defenders x attackers, as ``nash``): the union of the supports of all its
    equilibria, which is unique where a single mixture's support is not (a degenerate game
    has a face of equilibria, and which vertex a solver returns depends on the order of the
    strategies). Two GLOP LPs: of the cone of optimal mixtures, each strategy's weight,
    capped at 1, summed and maximised."""
    payoff = np.asarray(payoff, dtype=np.float64)
    if value is None:
        value = nash(payoff)[0]
    slack = _SLACK * max(1.0, float(np.abs(payoff).max()))
    # the defender: u >= 0 with payoff.T @ u <= (value + slack) * sum(u); z <= min(u, 1)
    defenders = _cone_support(payoff.T - (value + slack))[0]
    # the attacker: w >= 0 with payoff @ w >= (value - slack) * sum(w)
    attackers = _cone_support((value - slack) - payoff)[0]
    return defenders, attackers


def largest_equilibrium(payoff: np.ndarray, value: float | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """An equilibrium mixture of each team whose support is ``nash_support``'s (all of it)."""
    payoff = np.asarray(payoff, dtype=np.float64)
    if value is None:
        value = nash(payoff)[0]
    slack = _SLACK * max(1.0, float(np.abs(payoff).max()))
    return (_cone_support(payoff.T - (value + slack))[1],
            _cone_support((value - slack) - payoff)[1])


def best_responses(payoff: np.ndarray, resolution: float, value: float | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Each team's strategies whose payoff against the other team's equilibrium mixture of
    the largest support (``nash_support``'s) is within ``resolution`` of the game's value:
    with 0, the union of the equilibria's supports (strict complementarity); above 0, the
    strategies that miss being in it by less than ``resolution``."""
    payoff = np.asarray(payoff, dtype=np.float64)
    if value is None:
        value = nash(payoff)[0]
    slack = _SLACK * max(1.0, float(np.abs(payoff).max()))
    _, x = _cone_support(payoff.T - (value + slack))
    _, y = _cone_support((value - slack) - payoff)
    near = resolution + _TIGHT * slack
    return payoff @ y <= value + near, x @ payoff >= value - near


_TIGHT = 10.0
"""Slacks within which a payoff counts as the value's (a best response)."""
CONE_PARAMETERS = "use_preprocessing: true"
"""GLOP's own defaults for ``_cone_support``'s LP (with the tightened tolerances of
``GLOP_PARAMETERS`` its scaled variables make it cycle)."""
_CONE_SCALE = 1e4
"""Most weight one strategy takes in ``_cone_support``'s scaled mixtures (a strategy in the
support with less than 1 / this of weight in every equilibrium is missed)."""


def _cone_support(constraints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Of u >= 0 with ``constraints @ u <= 0``: which u_i can be positive (z_i <= u_i,
    z_i <= 1, sum z maximised), and that u scaled to sum 1 (positive on all of them)."""
    rows, n = constraints.shape
    inf = np.inf
    matrix = np.zeros((rows + n, 2 * n))
    matrix[:rows, :n] = constraints
    matrix[rows:, :n] = -np.eye(n)
    matrix[rows:, n:] = np.eye(n)
    objective = np.concatenate([np.zeros(n), -np.ones(n)])
    var_lb = np.zeros(2 * n)
    var_ub = np.concatenate([np.full(n, _CONE_SCALE), np.ones(n)])
    z = _glop(objective, matrix, np.full(rows + n, -inf), np.zeros(rows + n), var_lb, var_ub,
              CONE_PARAMETERS)
    u = z[:n] / max(z[:n].sum(), 1e-300)
    u = np.where(u < _WEIGHT_FLOOR, 0.0, u)
    return z[n:] > 0.5, u / max(u.sum(), 1e-300)


def alpha_rank(payoff: np.ndarray, *, alpha: float = ALPHA,
               m: int = POPULATION) -> tuple[np.ndarray, np.ndarray]:
    """Each defender's and each attacker's mass in alpha-rank's stationary distribution over
    profiles (defender, attacker); the defenders' fitness is ``-payoff``, the attackers'
    ``payoff``."""
    d, a = _alpha_masses(np.asarray(payoff, dtype=np.float64)[None], alpha, m)
    return d[0], a[0]


def _alpha_masses(payoffs: np.ndarray, alpha: float = ALPHA, m: int = POPULATION
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``alpha_rank`` of each of ``payoffs`` (games, defenders, attackers), all at once (up to
    ``ALPHA_BLOCK`` entries of chains at a time)."""
    n_games, n_d, n_a = payoffs.shape
    n = n_d * n_a
    per = max(1, ALPHA_BLOCK // (n * n))
    if n_games > per:
        blocks = [_alpha_masses(payoffs[i:i + per], alpha, m) for i in range(0, n_games, per)]
        return (np.concatenate([d for d, _ in blocks]), np.concatenate([a for _, a in blocks]))
    if n == 1:
        return np.ones((n_games, 1)), np.ones((n_games, 1))
    eta = 1.0 / ((n_d - 1) + (n_a - 1))

    def fixation(gain: np.ndarray) -> np.ndarray:
        u = alpha * gain
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            rho = np.expm1(-u) / np.expm1(-m * u)
        rho = np.where(np.abs(u) < 1e-14, 1.0 / m, rho)
        return np.nan_to_num(rho, nan=0.0, posinf=0.0)  # e^(-m u) overflowed: rho is 0

    chain = np.zeros((n_games, n_d, n_a, n_d, n_a))
    g, d, a = np.arange(n_games)[:, None, None, None], np.arange(n_d), np.arange(n_a)
    # a defender population playing d adopts d2 against attacker a: fitness -payoff
    rho_d = fixation(-(payoffs[:, None, :, :] - payoffs[:, :, None, :]))  # [g, d, d2, a]
    chain[g, d[:, None, None], a[None, None, :], d[None, :, None], a[None, None, :]] = (
        eta * rho_d)
    rho_a = fixation(payoffs[:, :, None, :] - payoffs[:, :, :, None])  # [g, d, a, a2]
    chain[g, d[:, None, None], a[None, :, None], d[:, None, None], a[None, None, :]] = (
        eta * rho_a)
    flat = chain.reshape(n_games, n, n)
    diagonal = np.arange(n)
    flat[:, diagonal, diagonal] = 0.0
    flat[:, diagonal, diagonal] = 1.0 - flat.sum(axis=2)
    system = flat.transpose(0, 2, 1) - np.eye(n)
    system[:, -1] = 1.0
    rhs = np.zeros(n)
    rhs[-1] = 1.0
    pi = np.empty((n_games, n))
    regular = np.linalg.cond(system) < _CONDITION
    pi[regular] = np.linalg.solve(system[regular], np.broadcast_to(
        rhs[:, None], (int(regular.sum()), n, 1)))[..., 0]
    for i in np.flatnonzero(~regular):  # a chain of more than one closed class
        pi[i] = np.linalg.lstsq(system[i], rhs, rcond=None)[0]
    pi = np.clip(pi, 0.0, None)
    pi = (pi / pi.sum(axis=1, keepdims=True)).reshape(n_games, n_d, n_a)
    return pi.sum(axis=2), pi.sum(axis=1)


def _interval(samples: np.ndarray, point: np.ndarray | float) -> list[dict[str, float]] | dict:
    low, high = np.quantile(samples, [0.025, 0.975], axis=0)
    if np.ndim(point) == 0:
        return {"mean": float(point), "low": float(low), "high": float(high)}
    return [{"mean": float(p), "low": float(lo), "high": float(hi)}
            for p, lo, hi in zip(np.asarray(point), low, high, strict=True)]


def _named(names: Sequence[str], stats: list[dict[str, float]]) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = [{"strategy": n, **s} for n, s in zip(names, stats, strict=True)]
    out.sort(key=lambda e: (-e["mean"], e["strategy"]))
    return out


def _bootstrap(sums: np.ndarray, counts: np.ndarray, payoff: np.ndarray,
               merged: tuple[tuple, tuple], rounds: int) -> dict[str, list]:
    """The meta-game's figures in each of ``rounds`` resamples of the seeds (none with fewer
    than two): value, Nash mixtures and alpha-rank masses."""
    boot: dict[str, list] = {"value": [], "x": [], "y": [], "rd": [], "ra": []}
    k = len(sums)
    if k < 2:
        return boot
    rng, shape = np.random.default_rng(0), payoff.shape
    per = max(1, RESAMPLE_BLOCK // k)  # rounds per block: memory stays flat in the seeds
    resample = _resampler(sums.reshape(k, -1), counts.reshape(k, -1))
    for first in range(0, rounds, per):
        n = min(per, rounds - first)
        resampled_sums, resampled_counts = resample(rng.integers(0, k, size=(n, k)))
        samples = np.where(resampled_counts > 0,
                           resampled_sums / np.maximum(resampled_counts, 1),
                           payoff.ravel()).reshape(n, *shape)
        v, bx, by = _nash_many(samples, *merged)
        rd, ra = _alpha_masses(samples)
        for key, items in zip(boot, (v, bx, by, rd, ra), strict=True):
            boot[key].extend(items)
    return boot


Resample = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""Draws of seeds (rounds, seeds) -> each round's sums and counts (rounds, cells)."""


def _resampler(sums: np.ndarray, counts: np.ndarray) -> Resample:
    """For draws of seeds (rounds, seeds), each round's sums and counts (rounds, cells): the
    per-seed ``sums`` and ``counts`` (seeds, cells) of the drawn seeds added up."""
    k, cells = sums.shape
    per_seed = np.concatenate([sums, counts], axis=1)
    whole = per_seed.astype(np.int64)
    if not np.array_equal(whole, per_seed):  # fractions: in floating point, by BLAS
        def floating(draw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            n = len(draw)
            times = np.bincount((draw + k * np.arange(n)[:, None]).ravel(),
                                minlength=n * k).reshape(n, k).astype(np.float64)
            return times @ sums, times @ counts

        return floating
    # Whole numbers (stored scores are) take few values, so seeds alike in all of them are
    # one kind: a round's figures are its draws of each kind times the kind's, in integers,
    # exact and so the same as in floating point in any order (and no BLAS thread spins).
    order = np.lexsort(whole.T)
    ordered = whole[order]
    first = np.r_[True, (ordered[1:] != ordered[:-1]).any(axis=1)]
    kinds, kind = ordered[first], np.empty(k, dtype=np.int64)
    kind[order] = np.cumsum(first) - 1
    g = len(kinds)

    def counted(draw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        times = np.stack([np.bincount(kind[seeds], minlength=g) for seeds in draw])
        figures = (times @ kinds).astype(np.float64)
        return figures[:, :cells], figures[:, cells:]

    return counted


def metagame(matches: MatchTable | Iterable[dict[str, Any]], *,
             rounds: int = META_BOOTSTRAP) -> dict | None:
    """Nash equilibrium and alpha-rank of a run's defender x attacker game with bootstrap
    intervals; None when some pairing has no match (the game is not defined yet)."""
    tensor = payoff_tensor(matches)
    sums, counts = tensor["sums"], tensor["counts"]
    if sums.size == 0:
        return None
    total = counts.sum(axis=0)
    if (total == 0).any():
        return None
    payoff = sums.sum(axis=0) / total
    # Strategies equal on every seed are equal in every resample: merged once, for all.
    per_seed = np.stack([sums, counts])  # (2, seeds, defenders, attackers)
    rows = _groups(np.moveaxis(per_seed, 2, 0))
    cols = _groups(np.moveaxis(per_seed, 3, 0))
    value, x, y = _nash(payoff, rows, cols)
    mass_d, mass_a = alpha_rank(payoff)
    k = len(tensor["seeds"])
    boot = _bootstrap(sums, counts, payoff, (rows, cols), rounds)
    arrays = {key: np.array(v) if v else None for key, v in boot.items()}

    def stats(key: str, point: np.ndarray | float) -> Any:
        samples = arrays[key]
        if samples is None:
            return ({"mean": float(point), "low": float(point), "high": float(point)}
                    if np.ndim(point) == 0 else
                    [{"mean": float(p), "low": float(p), "high": float(p)}
                     for p in np.asarray(point)])
        return _interval(samples, point)

    defenders, attackers = tensor["defenders"], tensor["attackers"]
    return {
        "payoff": payoff.tolist(), "defenders": defenders, "attackers": attackers,
        "seeds": k, "rounds": rounds if k >= 2 else 0,
        "value": stats("value", value),
        "nash": {"defenders": _named(defenders, stats("x", x)),
                 "attackers": _named(attackers, stats("y", y))},
        "alpharank": {"alpha": ALPHA, "m": POPULATION,
                      "defenders": _named(defenders, stats("rd", mass_d)),
                      "attackers": _named(attackers, stats("ra", mass_a))},
    }
