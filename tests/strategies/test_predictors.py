"""The built-in predictors: shapes, conservation, the behaviour each G is meant to have."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.conftest import make_arena
from tournament.cli import main
from tournament.errors import SpecError
from tournament.game.team import Team
from tournament.planning.feedback import defense_kernel
from tournament.planning.predictor import PredictionError, Situation, cached_operator
from tournament.plugins.manager import predictor_registry
from tournament.strategies.predictors import (
    GAlt,
    GAttack,
    GCombined,
    GDefense,
    GRoute,
    GVelocity,
    KnownPath,
    Uniform,
)


def random_sectors(arena, k, rng, *, defenders=False):
    allowed = np.flatnonzero(arena.defender_mask if defenders else arena.free_mask & ~arena.dz_mask)
    return rng.choice(allowed, size=k, replace=False)


@pytest.mark.parametrize("spec", ["g-defense", "g-alt", "g-alt:n_dsn=3", "g-velocity",
                                  "g-combined", "uniform", "g-combined:second=uniform", "g-route",
                                  "g-route:wander=0"])
def test_mass_is_conserved_and_never_on_obstacles(spec, arenas):
    predictor = predictor_registry().create(spec)
    rng = np.random.default_rng(0)
    for name in arenas.names():
        arena = arenas.get(name)
        now = random_sectors(arena, 3, rng)
        prev = np.array([rng.choice(arena.neighbours_of(s)) for s in now])
        out = predictor.predict(arena, Situation(now, enemy_prev=prev), 8)
        assert out.shape == (8, 3, arena.n_sectors)
        assert out.min() >= 0
        assert np.allclose(out.sum(axis=2), 1.0)
        assert out[:, :, arena.obstacle_mask].sum() == 0


def test_g_attack_conserves_mass_and_keeps_defenders_out_of_the_dz(thesis):
    rng = np.random.default_rng(1)
    defenders = random_sectors(thesis, 3, rng, defenders=True)
    attackers = np.array([0, 19, 299])
    out = GAttack().predict(thesis, Situation(defenders, Team.DEFENDER, own=attackers), 6)
    assert np.allclose(out.sum(axis=2), 1.0)
    assert out[:, :, thesis.dz_mask].sum() == 0


def test_defense_kernels_favour_sectors_closer_to_the_dz(arenas):
    for name in arenas.names():
        arena = arenas.get(name)
        beta = arena.dist_to_dz_centre
        for n_dsn in (None, 6):
            p = defense_kernel(arena, n_dsn)
            for s in np.flatnonzero(arena.free_mask & ~arena.dz_mask):
                lo, hi = p.indptr[s], p.indptr[s + 1]
                b, prob = beta[p.indices[lo:hi]], p.data[lo:hi]
                order = np.argsort(b, kind="stable")
                # Closer sectors are at least as likely as farther ones.
                assert (np.diff(prob[order])[np.diff(b[order]) > 0] <= 1e-15).all()


def test_expected_distance_to_the_dz_never_rises_when_few_sectors_are_allowed(arenas):
    rng = np.random.default_rng(2)
    for name in arenas.names():
        arena = arenas.get(name)
        beta = np.where(np.isfinite(arena.dist_to_dz_centre), arena.dist_to_dz_centre, 0)
        now = random_sectors(arena, 6, rng)
        out = GAlt(n_dsn=4).predict(arena, Situation(now), 12)
        expected = np.vstack([beta[now], (out * beta).sum(axis=2)])  # (stage, unit)
        assert (np.diff(expected, axis=0) <= 1e-12).all()


def test_thesis_g_matrices_can_raise_the_expected_distance(thesis):
    """(4.34) and (4.41) with n_dsn = 6 do not always lower the expected distance to the DZ.

    From a corner of a distance ring most neighbours are farther away, and (4.34) makes the
    probabilities nearly uniform (the thesis says as much about Figure 4.6), so the expected
    distance after one stage can exceed the current one. Measured on thesis-300: at most
    0.435 sectors for g-defense (23 % of sectors), 0.153 for g-alt, n_dsn = 6 (8 %).
    """
    beta = thesis.dist_to_dz_centre
    free = thesis.free_mask & ~thesis.dz_mask
    for n_dsn, bound in ((None, 0.44), (6, 0.16)):
        rise = (defense_kernel(thesis, n_dsn) @ beta - beta)[free]
        assert 0 < rise.max() < bound
    rise = (defense_kernel(thesis, 5) @ beta - beta)[free]
    assert rise.max() < 0


def test_g_velocity_moves_mass_along_the_last_direction():
    arena = make_arena(width=15, height=15, defense_zone={"sectors": [[14, 14]]},
                       defenders={"count": 1, "start": [[13, 14]]},
                       attackers={"count": 1, "start": [[7, 2]]})
    now, prev = np.array([7 * 15 + 3]), np.array([7 * 15 + 2])  # moved east
    out = GVelocity().predict(arena, Situation(now, enemy_prev=prev), 4)
    cols = (out[:, 0, :] * arena.cols).sum(axis=1)
    rows = (out[:, 0, :] * arena.rows).sum(axis=1)
    assert (np.diff(np.concatenate([[3.0], cols])) > 0.5).all()  # 3/4 - ... eastward each stage
    assert np.allclose(rows, 7.0)  # symmetric about its row


def test_g_alt_on_the_whole_neighbourhood_equals_g_defense(thesis):
    s = Situation(np.array([0, 19, 299, 45]))
    assert np.array_equal(GAlt(n_dsn=9).predict(thesis, s, 6), GDefense().predict(thesis, s, 6))


def test_g_combined_is_the_average_of_its_parts(thesis):
    s = Situation(np.array([45]), enemy_prev=np.array([44]))
    one = GCombined().predict(thesis, s, 1)
    expected = (GAlt().predict(thesis, s, 1) + GVelocity().predict(thesis, s, 1)) / 2
    assert np.allclose(one, expected)


def test_g_combined_weighs_its_parts_by_share(thesis):
    s = Situation(np.array([45, 200]), enemy_prev=np.array([44, 181]))
    first, second = GAlt().predict(thesis, s, 4), GVelocity().predict(thesis, s, 4)
    assert np.allclose(GCombined(share=1.0).predict(thesis, s, 4), first)
    assert np.allclose(GCombined(share=0.0).predict(thesis, s, 4), second)
    mixed = GCombined(share=0.2).predict(thesis, s, 4)
    assert not np.allclose(mixed, GCombined().predict(thesis, s, 4))
    # each stage's operator is the weighted mean, so one stage ahead the prediction is too
    one = GCombined(share=0.2).predict(thesis, s, 1)
    parts = 0.2 * GAlt().predict(thesis, s, 1) + 0.8 * GVelocity().predict(thesis, s, 1)
    assert np.allclose(one, parts)
    assert np.allclose(mixed.sum(axis=2), 1.0)
    with pytest.raises(ValueError, match=r"share must be from 0 to 1, not 1\.5"):
        GCombined(share=1.5)


def test_g_attack_pulls_defenders_towards_the_most_probable_attackers(thesis):
    attacker = np.array([0])
    defender = np.array([thesis.sector(7, 6)])
    predictor = GAttack()
    targets = predictor.most_probable(thesis, attacker, 6)
    assert targets[0, 0] == 0
    mp = GAlt().predict(thesis, Situation(attacker), 5).argmax(axis=2)[:, 0]
    assert targets[1:, 0].tolist() == mp.tolist()
    situation = Situation(defender, Team.DEFENDER, own=attacker)
    out = predictor.predict(thesis, situation, 6)
    base = Uniform().predict(thesis, situation, 6)
    for t in range(6):
        d = thesis.distances_from(targets[t : t + 1], defenders=True)[0]
        d = np.where(np.isfinite(d), d, 0.0)  # no defender mass is ever in the DZ
        # Stage t + 1 is reached by moving towards the stage-t targets: closer than at random.
        assert (out[t, 0] * d).sum() < (base[t, 0] * d).sum()


def test_g_attack_needs_the_attackers():
    with pytest.raises(PredictionError, match="needs the attackers"):
        GAttack().predict(make_arena(), Situation(np.array([10]), Team.DEFENDER), 2)


def test_known_path_follows_the_oracle_and_needs_one(thesis):
    plan = np.array([[1, 40], [2, 41], [3, 42]])
    s = Situation(np.array([40]), units=np.array([1]), oracle=lambda h: plan[:h])
    out = KnownPath().predict(thesis, s, 3)
    assert out[:, 0, :].argmax(axis=1).tolist() == [40, 41, 42]
    assert out.sum() == 3
    with pytest.raises(PredictionError, match="needs the enemy's script"):
        KnownPath().predict(thesis, Situation(np.array([40])), 3)


def test_uniform_spreads_evenly():
    arena = make_arena()
    out = Uniform().predict(arena, Situation(np.array([8])), 1)
    assert np.allclose(out[0, 0, out[0, 0] > 0], 1 / 9)


def test_arena_only_operators_are_built_once(thesis):
    GAlt().predict(thesis, Situation(np.array([0])), 2)
    op = cached_operator(thesis, ("g-defense", 6), lambda: pytest.fail("rebuilt"))
    assert op.matrix.shape == (300, 300)
    assert defense_kernel(thesis, 6) is defense_kernel(thesis, 6)


def test_specs_and_parameters():
    registry = predictor_registry()
    assert registry.create("g-alt:n_dsn=4").n_dsn == 4
    with pytest.raises(SpecError, match="n_dsn must be at least 1"):
        registry.create("g-alt:n_dsn=0")
    with pytest.raises(SpecError, match="unknown predictor 'g-alt2'"):
        registry.create("g-alt2")
    with pytest.raises(SpecError, match="unknown predictor 'nope'"):
        registry.create("g-combined:first=nope")
    combined = registry.create('g-combined:first="g-alt:n_dsn=3",second=uniform')
    assert combined.first.n_dsn == 3 and combined.teams == (Team.ATTACKER,)


def test_predictors_command(capsys):
    assert main(["predictors", "--json"]) == 0
    items = {i["name"]: i for i in json.loads(capsys.readouterr().out)}
    assert {"g-defense", "g-alt", "g-attack", "g-velocity", "g-combined", "known-path",
            "uniform"} <= set(items)
    assert items["g-alt"]["parameters"][0] == {"name": "n_dsn", "type": "int", "default": 6,
                                               "doc": items["g-alt"]["parameters"][0]["doc"]}
    assert "4.41" in items["g-alt"]["description"]


def test_predict_command_json_and_picture(tmp_path, capsys):
    out = tmp_path / "p.png"
    argv = ["predict", "thesis-300", "g-alt:n_dsn=6", "--positions", "0,0:19,14:19",
            "--horizon", "4", "--out", str(out), "--json"]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["positions"] == [0, 19, 299]
    assert np.allclose(data["mass"], 1.0) and len(data["most_probable"]) == 4
    assert out.stat().st_size > 10_000 and out.read_bytes()[:4] == b"\x89PNG"
    assert main(["predict", "thesis-300", "g-velocity", "--positions", "45", "--prev", "44",
                 "--out", str(out)]) == 0
    assert "heat map" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "message"), [
    (["--positions", "0,x"], "--positions: 'x' is not a sector id"),
    (["--positions", "99:1"], "--positions: 99:1 is off the 20 x 15 grid"),
    (["--positions", "0", "--prev", "0,1"], "--prev: 2 sectors for 1 positions"),
    (["--positions", "0", "--team", "defender"], "predicts attackers, not defenders"),
    (["--positions", "0", "--out", "map.sqlite"], "--out map.sqlite: must end in .png, .svg"),
])
def test_predict_command_errors(argv, message, capsys, tmp_path):
    out = [] if "--out" in argv else ["--out", str(tmp_path / "x.png")]
    code = main(["predict", "thesis-300", "g-alt", *argv, *out])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err


def test_predict_writes_no_file_unasked(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["predict", "thesis-300", "g-alt", "--positions", "0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["figure"] is None
    assert list(tmp_path.iterdir()) == []


def test_g_route_moves_every_attacker_one_move_closer_or_sideways(thesis):
    rng = np.random.default_rng(1)
    now = random_sectors(thesis, 3, rng)
    out = GRoute(wander=0.3).predict(thesis, Situation(now, enemy_prev=now), 1)[0]
    for unit, here in enumerate(now.tolist()):
        there = np.flatnonzero(out[unit])
        gap = thesis.dist_to_dz[there] - thesis.dist_to_dz[here]
        assert set(gap.tolist()) <= {-1, 0}
        assert out[unit, there[gap == -1]].sum() == pytest.approx(
            1.0 if (gap == 0).sum() == 0 else 0.7)


def test_g_route_refuses_a_wander_outside_0_1():
    with pytest.raises(ValueError, match="wander"):
        GRoute(wander=1.5)


def test_predict_refuses_a_prediction_too_large_to_hold(capsys, monkeypatch):
    import tournament.cli.predict as command

    monkeypatch.setattr(command, "MAX_PREDICTION_VALUES", 300 * 10)
    assert main(["predict", "thesis-300", "g-alt", "--positions", "0", "--horizon", "10"]) == 0
    capsys.readouterr()
    assert main(["predict", "thesis-300", "g-alt", "--positions", "0", "--horizon", "11"]) == 2
    assert "--horizon 11: 11 stages x 1 units x 300 sectors is more than the 3,000 values" \
        in capsys.readouterr().err
