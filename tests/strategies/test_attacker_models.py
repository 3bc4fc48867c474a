"""Attacker models: the drill's line, the shortest path, and known LP attacks foretold."""

from __future__ import annotations

import numpy as np

from tournament import Observation
from tournament.play.simple import play_match
from tournament.strategies.attacker_models import LINE, SHORTEST, AttackerModels
from tournament.strategies.lp import RECOMMENDED_ATTACK


def defender_views(arena, strategies, attacker, seed, defender="assign"):
    """Each step's defender observation of a match of ``defender`` against ``attacker``."""
    record = play_match(arena, strategies.create(defender), strategies.create(attacker), seed)
    captured = {e["attacker"]: e["step"] for e in record.to_dict()["events"]}
    views = []
    for t in range(record.steps):
        enemy = np.array(record.attacker_positions[t])
        own = np.array(record.defender_positions[t])
        prev_own = np.array(record.defender_positions[max(t - 1, 0)])
        prev = np.array(record.attacker_positions[max(t - 1, 0)])
        active = np.array([captured.get(a, record.steps + 1) > t for a in range(len(enemy))])
        views.append(Observation(t, own, np.ones(len(own), bool), enemy, active, prev, prev_own))
    return views


def drone_scripts(arena, strategies, views, horizon):
    """The drones' own next ``horizon`` sectors at each view."""
    drone = strategies.create("drone")
    drone.start(arena, drone.teams[0], np.random.default_rng(0))
    return [drone.script(Observation(v.step, v.enemy, v.enemy_active, v.own,
                                     np.ones(len(v.own), bool), v.own_prev, v.enemy_prev),
                         horizon) for v in views]


def test_the_line_foretells_a_drone(thesis, strategies):
    views = defender_views(thesis, strategies, "drone", 3)[:4]
    models = AttackerModels(thesis, memory=3)
    for view, script in zip(views, drone_scripts(thesis, strategies, views, 4), strict=True):
        models.update(view)
        for a, sector in enumerate(view.enemy):
            path = models.line_path(a, int(sector), view.step)
            ahead = min(4, len(path) - 1)
            assert path[1:ahead + 1].tolist() == script[:ahead, a].tolist()


def test_a_drone_fits_the_line_and_a_shortest_path_walker_the_shortest_path(thesis, strategies):
    models = AttackerModels(thesis, memory=2)
    for view in defender_views(thesis, strategies, "drone", 3)[:3]:
        models.update(view)
    assert all(models.fits(a, LINE) for a in range(3))
    hop = thesis.next_towards_dz
    walker = AttackerModels(thesis, memory=2)
    own = np.array(thesis.defenders.start)
    prev = here = np.array([0])
    for t in range(3):
        walker.update(Observation(t, own, np.ones(3, bool), here, np.ones(1, bool), prev, own))
        prev, here = here, hop[here]
    assert walker.fits(0, SHORTEST)


def test_a_known_lp_attack_is_exact_and_the_others_drop_out(thesis, strategies):
    views = defender_views(thesis, strategies, RECOMMENDED_ATTACK, 1)
    models = AttackerModels(thesis, memory=3, known=("lp-attack", RECOMMENDED_ATTACK))
    foretold = 0
    for view in views:
        models.update(view)
        foretold += sum(models.foretold(int(a)) is not None
                        for a in np.flatnonzero(view.enemy_active))
    assert models.exact[:, 1].all()  # the recommended attack foretold every move
    assert not models.exact[:, 0].any()  # the thesis's did not
    assert models.next[0] is None  # and is no longer run
    assert foretold > 0


def test_nothing_is_foretold_of_an_attacker_no_lp_model_fits(thesis, strategies):
    models = AttackerModels(thesis, memory=3, known=("lp-attack",))
    for view in defender_views(thesis, strategies, "drone", 3)[:10]:
        models.update(view)
        assert all(models.foretold(a) is None for a in range(3))


def test_a_model_is_consistent_before_it_can_fit_and_may_foretell_while_exact(thesis,
                                                                               strategies):
    views = defender_views(thesis, strategies, "drone", 3)[:3]
    models = AttackerModels(thesis, memory=3, known=("lp-attack",))
    models.update(views[0])
    assert all(models.consistent(a, LINE) and not models.fits(a, LINE) for a in range(3))
    assert all(models.may_foretell(a) and models.foretold(a) is None for a in range(3))
    for view in views[1:]:
        models.update(view)
    assert all(models.consistent(a, LINE) for a in range(3))  # a drone keeps to its line
    assert not any(models.may_foretell(a) for a in range(3))  # the LP attack is no drone


def test_the_known_attack_forecasts_every_attacker_and_a_fork_moves_on_alone(thesis, strategies):
    views = defender_views(thesis, strategies, "lp-attack", 2)
    models = AttackerModels(thesis, memory=3, known=("lp-attack",))
    for view in views[:4]:
        models.update(view)
    active = views[4].enemy_active
    assert models.forecast(active)[active].tolist() == views[4].enemy[active].tolist()
    twin = models.fork()
    twin.update(views[4])
    assert int(twin.seen[0]) == int(models.seen[0]) + 1
    assert twin.next[0] is not models.next[0]
    drones = AttackerModels(thesis, memory=3, known=("lp-attack",))
    for view in defender_views(thesis, strategies, "drone", 3)[:3]:
        drones.update(view)
    assert drones.forecast(np.ones(3, bool)) is None
