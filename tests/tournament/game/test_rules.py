"""The rules of docs/game.md, one by one, on GameState."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import make_arena
from tournament.game.rules import ACTIVE, INFILTRATED, INTERCEPTED, GameState, IllegalMove
from tournament.game.team import Team


def sid(row: int, col: int) -> int:
    return row * 7 + col


def state(defenders, attackers, **arena_overrides) -> GameState:
    d = [sid(*p) for p in defenders]
    a = [sid(*p) for p in attackers]
    arena = make_arena(
        defenders={"count": len(d), "start": [list(divmod(s, 7)) for s in d]},
        attackers={"count": len(a), "start": [list(divmod(s, 7)) for s in a]},
        **arena_overrides,
    )
    return GameState(arena, np.array(d), np.array(a))


def test_interception_after_the_move():
    g = state([(1, 1)], [(0, 3)])
    events = g.advance([sid(1, 2)], [sid(1, 2)])
    assert [e.kind for e in events] == ["interception"]
    assert g.status[0] == INTERCEPTED and g.over
    assert events[0].defender == 0 and events[0].sector == sid(1, 2) and not events[0].swap


def test_defender_standing_still_intercepts_an_attacker_walking_in():
    g = state([(1, 1)], [(0, 0)])
    g.advance([sid(1, 1)], [sid(1, 1)])
    assert g.status[0] == INTERCEPTED


@pytest.mark.parametrize("swap_intercepts", [True, False])
def test_swap_rule_option(swap_intercepts):
    g = state([(1, 1)], [(1, 2)], rules={"swap_intercepts": swap_intercepts})
    events = g.advance([sid(1, 2)], [sid(1, 1)])
    if swap_intercepts:
        assert g.status[0] == INTERCEPTED and events[0].swap
    else:
        assert g.status[0] == ACTIVE and events == []


@pytest.mark.parametrize("capture", ["sector", "adjacent"])
def test_capture_rule_adjacent_takes_an_attacker_next_to_a_defender(capture):
    g = state([(1, 1), (5, 5)], [(0, 4), (4, 0)], rules={"capture": capture})
    events = g.advance([sid(1, 2), sid(5, 5)], [sid(0, 3), sid(5, 0)])  # (0,3) touches (1,2)
    if capture == "adjacent":
        assert [(e.attacker, e.defender, e.sector) for e in events] == [(0, 0, sid(0, 3))]
        assert g.status.tolist() == [INTERCEPTED, ACTIVE]  # (5,0) is 5 columns from (5,5)
    else:
        assert events == [] and g.status.tolist() == [ACTIVE, ACTIVE]


def test_adjacent_capture_follows_the_neighbourhood():
    four = state([(1, 1)], [(0, 4)], rules={"capture": "adjacent"}, neighbourhood=4)
    four.advance([sid(1, 1)], [sid(0, 3)])  # not touching
    assert four.status[0] == ACTIVE
    four.advance([sid(1, 2)], [sid(0, 2)])  # (0,2) is above (1,2): a 4-neighbour
    assert four.status[0] == INTERCEPTED
    diagonal = state([(1, 1)], [(0, 4)], rules={"capture": "adjacent"}, neighbourhood=4)
    diagonal.advance([sid(1, 2)], [sid(0, 3)])  # diagonal: not a 4-neighbour
    assert diagonal.status[0] == ACTIVE


@pytest.mark.parametrize("swap_intercepts", [True, False])
def test_crossing_diagonally_meets_half_way(swap_intercepts):
    # Attacker (1,1) -> (2,2) and defender (1,2) -> (2,1): both moves pass through (1.5, 1.5).
    g = state([(1, 2)], [(1, 1)], rules={"swap_intercepts": swap_intercepts})
    events = g.advance([sid(2, 1)], [sid(2, 2)])
    assert bool(g.status[0] == INTERCEPTED) is swap_intercepts
    assert bool(events) is swap_intercepts


def test_parallel_diagonals_do_not_meet():
    g = state([(1, 2)], [(1, 1)])
    g.advance([sid(2, 3)], [sid(2, 2)])
    assert g.status[0] == ACTIVE


def test_swap_default_is_on():
    assert make_arena().rules.swap_intercepts is True


def test_infiltration_makes_the_attacker_inactive_and_it_stays():
    g = state([(0, 6)], [(2, 2)])
    events = g.advance([sid(0, 6)], [sid(3, 3)])
    assert [e.kind for e in events] == ["infiltration"]
    assert g.status[0] == INFILTRATED and g.over
    # An inactive attacker's orders are ignored: it stays in the DZ.
    g.advance([sid(0, 6)], [sid(2, 2)])
    assert g.attackers[0] == sid(3, 3) and len(g.events) == 1


def test_intercepted_attacker_stays_and_no_longer_counts():
    g = state([(1, 1)], [(0, 0), (4, 4)])
    g.advance([sid(1, 1)], [sid(1, 1), sid(4, 4)])
    assert g.status.tolist() == [INTERCEPTED, ACTIVE]
    g.advance([sid(1, 2)], [sid(0, 0), sid(3, 3)])  # attacker 0's order is ignored
    assert g.attackers.tolist() == [sid(1, 1), sid(3, 3)]
    assert g.status.tolist() == [INTERCEPTED, INFILTRATED]


def test_defenders_may_not_enter_the_dz():
    g = state([(2, 3)], [(0, 0)])
    with pytest.raises(IllegalMove, match="in the defense zone") as info:
        g.advance([sid(3, 3)], [sid(0, 0)])
    assert info.value.team is Team.DEFENDER


def test_obstacles_are_closed_to_everyone():
    g = state([(2, 1)], [(0, 0)], obstacles=[[1, 1]])
    with pytest.raises(IllegalMove, match="obstacle") as info:
        g.advance([sid(2, 1)], [sid(1, 1)])
    assert info.value.team is Team.ATTACKER
    with pytest.raises(IllegalMove, match="obstacle"):
        g.advance([sid(1, 1)], [sid(0, 0)])


@pytest.mark.parametrize(
    ("orders", "message"),
    [
        ([sid(4, 1)], "not a move to a neighbouring sector"),
        ([sid(0, 6)], "not a move to a neighbouring sector"),  # wraps round a row: not adjacent
        ([49], "off the grid"),
        ([-1], "off the grid"),
        ([sid(2, 1), sid(2, 1)], "expected 1 destinations"),
        (["x"], "must be sector ids"),
        ([1.5], "must be sector ids"),
        (None, "expected 1 destinations"),
    ],
)
def test_illegal_orders(orders, message):
    g = state([(2, 1)], [(0, 0)])
    with pytest.raises(IllegalMove, match=message):
        g.advance(orders, [sid(0, 0)])


def test_a_row_edge_is_not_a_neighbour():
    g = state([(2, 6)], [(0, 0)])
    with pytest.raises(IllegalMove, match="not a move"):
        g.advance([sid(3, 0)], [sid(0, 0)])


def test_whole_floats_are_accepted_as_ids():
    g = state([(2, 1)], [(0, 0)])
    g.advance(np.array([float(sid(2, 2))]), [sid(0, 1)])
    assert g.defenders.tolist() == [sid(2, 2)]


def test_at_most_one_unit_of_a_team_per_sector():
    g = state([(1, 1), (1, 3)], [(5, 5)])
    with pytest.raises(IllegalMove, match=r"units \[0, 1\] would both end in sector 9"):
        g.advance([sid(1, 2), sid(1, 2)], [sid(5, 5)])


def test_units_sensed_in_one_sector_may_stay_there_but_not_be_joined():
    from tournament.game.rules import validate_orders

    arena = make_arena()
    here = np.array([sid(1, 1), sid(1, 1), sid(3, 3)])  # as the Cornell engine may sense them
    on = np.ones(3, dtype=bool)
    stay = validate_orders(arena, Team.ATTACKER, here, on, here, one_move=False)
    assert stay == here.tolist()
    with pytest.raises(IllegalMove, match="would both end in sector"):
        validate_orders(arena, Team.ATTACKER, here, on, [sid(1, 1), sid(1, 1), sid(1, 1)],
                        one_move=False)


def test_inactive_attackers_do_not_block_teammates():
    g = state([(0, 6)], [(2, 2), (1, 1)])
    g.advance([sid(0, 6)], [sid(3, 3), sid(2, 2)])
    g.advance([sid(0, 6)], [sid(3, 3), sid(3, 3)])
    assert g.status.tolist() == [INFILTRATED, INFILTRATED]


def test_units_are_conserved_over_random_legal_play():
    arena = make_arena(defenders={"count": 2, "start": [[2, 3], [4, 3]]},
                       attackers={"count": 3, "spawn": [{"border": 1}]})
    rng = np.random.default_rng(5)
    g = GameState(arena, np.array([sid(2, 3), sid(4, 3)]), arena.attackers.sample(rng))
    from tournament.game.moves import candidates, resolve_clashes

    for _ in range(40):
        d = [rng.choice(candidates(arena, s, defender=True)) for s in g.defenders]
        a = [rng.choice(candidates(arena, s, defender=False)) for s in g.attackers]
        g.advance(resolve_clashes(g.defenders, d), resolve_clashes(g.attackers, a, g.active))
        assert len(g.defenders) == 2 and len(g.attackers) == 3
        counts = {k: int((g.status == k).sum()) for k in (ACTIVE, INTERCEPTED, INFILTRATED)}
        kinds = [e.kind for e in g.events]
        assert counts[INTERCEPTED] == kinds.count("interception")
        assert counts[INFILTRATED] == kinds.count("infiltration")
        assert sum(counts.values()) == 3
        assert not arena.dz_mask[g.defenders].any()


def test_a_resumed_state_plays_on_from_where_a_team_saw_the_match():
    arena = state([(1, 1)], [(0, 3), (0, 0)]).arena
    g = GameState.resumed(arena, np.array([sid(1, 1)]), np.array([sid(0, 3), sid(0, 0)]),
                          np.array([True, False]), step=7)
    assert g.step == 7 and g.status.tolist() == [ACTIVE, INTERCEPTED] and g.events == []
    events = g.advance([sid(1, 2)], [sid(1, 2), sid(0, 0)])
    assert [(e.step, e.kind, e.attacker) for e in events] == [(8, "interception", 0)]
    assert g.over


@pytest.mark.parametrize(("defenders", "attackers", "message"), [
    ([sid(1, 1), sid(1, 1)], [sid(0, 3)], "invalid defender start positions"),
    ([sid(1, 1)], [sid(0, 3), sid(0, 3)], "invalid attacker start positions"),
    ([sid(1, 1), sid(1, 2)], [sid(0, 3), sid(1, 2)], "start in the same sector"),
])
def test_a_start_with_two_units_in_one_sector_is_refused(defenders, attackers, message):
    g = state([(1, 1)], [(0, 3)])
    with pytest.raises(ValueError, match=message):
        GameState(g.arena, np.array(defenders), np.array(attackers))
