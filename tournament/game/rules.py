"""The rules of the game (docs/game.md): move validation, interception, infiltration."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from tournament.game.arena import Arena
from tournament.game.team import Team

ACTIVE, INTERCEPTED, INFILTRATED = 0, 1, 2
STATUS_NAMES = {ACTIVE: "active", INTERCEPTED: "intercepted", INFILTRATED: "infiltrated"}


class IllegalMove(Exception):
    """A team's orders break the rules; the match ends with status ``illegal_move``."""

    def __init__(self, team: Team, message: str) -> None:
        self.team = team
        super().__init__(message)


@dataclass(frozen=True)
class Event:
    """An interception or an infiltration, as it happened."""

    step: int
    """The step (1-based) after whose moves it happened."""
    kind: str
    """``interception`` or ``infiltration``."""
    attacker: int
    sector: int
    defender: int | None = None
    swap: bool = False
    """An interception by two units swapping sectors (rule option ``swap_intercepts``)."""

    def to_dict(self) -> dict[str, Any]:
        """The event as a JSON-ready dict."""
        return {"step": self.step, "kind": self.kind, "attacker": self.attacker,
                "sector": self.sector, "defender": self.defender, "swap": self.swap}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Event:
        """The inverse of ``to_dict``."""
        return cls(**data)


class GameState:
    """Positions and attacker states of a match in progress, advanced one step at a time."""

    def __init__(self, arena: Arena, defenders: np.ndarray, attackers: np.ndarray) -> None:
        self.arena = arena
        self.defenders = np.array(defenders, dtype=np.int64)
        self.attackers = np.array(attackers, dtype=np.int64)
        self.status = np.zeros(len(self.attackers), dtype=np.int8)
        self.step = 0
        self.events: list[Event] = []
        self._check_start()

    def _check_start(self) -> None:
        arena = self.arena
        for team, pos in ((Team.DEFENDER, self.defenders), (Team.ATTACKER, self.attackers)):
            bad = ~arena.free_mask[pos] | arena.dz_mask[pos]
            if bad.any() or len(set(pos.tolist())) != len(pos):
                raise ValueError(f"invalid {team.value} start positions {pos.tolist()}")
        if not set(self.defenders.tolist()).isdisjoint(self.attackers.tolist()):
            raise ValueError("a defender and an attacker start in the same sector")

    @classmethod
    def resumed(cls, arena: Arena, defenders: np.ndarray, attackers: np.ndarray,
                active: np.ndarray, step: int) -> GameState:
        """A match in progress as a team sees it (for a strategy's own look-ahead): the
        attackers no longer active are marked intercepted; no events yet."""
        state = cls.__new__(cls)
        state.arena = arena
        state.defenders = np.array(defenders, dtype=np.int64)
        state.attackers = np.array(attackers, dtype=np.int64)
        state.status = np.where(active, ACTIVE, INTERCEPTED).astype(np.int8)
        state.step = int(step)
        state.events = []
        return state

    @property
    def active(self) -> np.ndarray:
        """Which attackers are still active."""
        return self.status == ACTIVE

    @property
    def over(self) -> bool:
        """True when no attacker is active."""
        return ACTIVE not in self.status.tolist()  # a few attackers: faster than numpy

    def validate(self, team: Team, destinations: Any) -> list[int]:
        """Check a team's orders; return them as a list of sector ids or raise IllegalMove."""
        if team is Team.DEFENDER:
            current, moving = self.defenders, [True] * len(self.defenders)
        else:
            current, moving = self.attackers, [s == ACTIVE for s in self.status.tolist()]
        return validate_orders(self.arena, team, current, moving, destinations)

    def _crossing(self, a_from: int, a_to: int, d_old: list[int], d_new: list[int]
                  ) -> int | None:
        """The defender that met this attacker half-way: they swapped sectors, or crossed
        diagonally (both moves have the same midpoint)."""
        w = self.arena.width
        ar, ac = a_from // w + a_to // w, a_from % w + a_to % w
        for d, (f, t) in enumerate(zip(d_old, d_new, strict=True)):
            if f != t and f // w + t // w == ar and f % w + t % w == ac:
                return d
        return None

    def _neighbour(self, sector: int, defenders: list[int]) -> int | None:
        """The lowest-numbered defender in a sector neighbouring ``sector`` (rule
        ``capture = "adjacent"``), in the arena's neighbourhood."""
        near = np.flatnonzero(self.arena.grid_gap(sector, defenders) == 1)
        return int(near[0]) if len(near) else None

    def advance(self, defender_orders: Any, attacker_orders: Any) -> list[Event]:
        """Validate both teams' orders, move everyone at once and apply the rules."""
        d_new = self.validate(Team.DEFENDER, defender_orders)
        a_new = self.validate(Team.ATTACKER, attacker_orders)
        d_old, a_old = self.defenders.tolist(), self.attackers.tolist()
        status = self.status.tolist()
        self.step += 1
        events: list[Event] = []
        where = {s: i for i, s in enumerate(d_new)}
        swap_rule = self.arena.rules.swap_intercepts
        adjacent = self.arena.rules.capture == "adjacent"
        dz = self.arena.dz_set
        for i, s in enumerate(a_new):
            if status[i] != ACTIVE:
                continue
            # After the move: an active attacker sharing a sector with a defender is intercepted.
            if s in where:
                events.append(Event(self.step, "interception", i, s, where[s]))
                status[i] = INTERCEPTED
                continue
            if adjacent:
                d = self._neighbour(s, d_new)
                if d is not None:
                    events.append(Event(self.step, "interception", i, s, d))
                    status[i] = INTERCEPTED
                    continue
            if swap_rule and s != a_old[i]:
                d = self._crossing(a_old[i], s, d_old, d_new)
                if d is not None:
                    events.append(Event(self.step, "interception", i, s, d, swap=True))
                    status[i] = INTERCEPTED
                    continue
            if s in dz:
                events.append(Event(self.step, "infiltration", i, s))
                status[i] = INFILTRATED
        self.defenders = np.array(d_new, dtype=np.int64)
        self.attackers = np.array(a_new, dtype=np.int64)
        self.status = np.array(status, dtype=np.int8)
        self.events.extend(events)
        return events


def validate_orders(arena: Arena, team: Team, current: np.ndarray,
                    active: np.ndarray | list[bool], destinations: Any, *,
                    one_move: bool = True) -> list[int]:
    """Check one team's orders against where its units are (as far as it knows): a
    neighbour or staying (unless ``one_move`` is off: robots that drive at bounded speed may
    be sent farther), never an obstacle, never the DZ for a defender, no two units in one
    sector (unless they are both there already and stay: sensed positions, as on the Cornell
    engine, can put two robots in one sector). Returns the destinations (inactive units stay)
    or raises IllegalMove."""
    try:
        dest = np.asarray(destinations)
    except Exception as exc:  # an object numpy cannot read
        raise IllegalMove(team, f"orders are not a sequence of sector ids: {exc}") from None
    if dest.shape != current.shape:
        raise IllegalMove(
            team, f"expected {len(current)} destinations (one per unit), got shape "
                  f"{dest.shape}: {_show(destinations)}"
        )
    if dest.dtype.kind not in "iu":
        whole = dest.dtype.kind == "f" and np.all(np.isfinite(dest))
        if not (whole and np.all(dest == dest.round())):
            raise IllegalMove(team, f"destinations must be sector ids: {_show(destinations)}")
    # Teams are small (units, not sectors): plain Python on lists beats numpy here.
    out = dest.tolist() if dest.dtype.kind in "iu" else [int(x) for x in dest.tolist()]
    here = current.tolist()
    moving = active if type(active) is list else np.asarray(active, dtype=bool).tolist()
    n, width, diagonal = arena.n_sectors, arena.width, arena.neighbourhood == 8
    defender = team is Team.DEFENDER
    closed = arena.defender_closed if defender else arena.attacker_closed
    known = arena.defender_moves if defender else arena.attacker_moves
    seen: dict[int, int] = {}
    for i, s in enumerate(out):
        if not moving[i]:
            out[i] = here[i]
            continue
        c = here[i]
        if one_move and 0 <= c < n:  # a legal move, known as such: on to the shared sector
            targets = known.get(c) or arena.one_move_targets(c, defender)
            if s in targets:
                if s in seen and not (s == c == here[seen[s]]):
                    raise IllegalMove(team, f"units [{seen[s]}, {i}] would both end in "
                                            f"sector {s}")
                seen[s] = i
                continue
        if s < 0 or s >= n:
            raise IllegalMove(team, f"unit {i}: sector {s} is off the grid")
        dr, dc = abs(s // width - c // width), abs(s % width - c % width)
        if one_move and ((dr > 1 or dc > 1) if diagonal else (dr + dc > 1)):
            raise IllegalMove(
                team, f"unit {i}: {c} -> {s} is not a move to a neighbouring sector"
            )
        if s in closed:
            what = "an obstacle" if arena.obstacle_mask[s] else "in the defense zone"
            raise IllegalMove(team, f"unit {i}: sector {s} is {what}")
        if s in seen and not (s == c == here[seen[s]]):  # sharing a sector by staying in it
            raise IllegalMove(team, f"units [{seen[s]}, {i}] would both end in sector {s}")
        seen[s] = i
    return out


def _show(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
