"""The rules of the game (SPEC section 1): move validation, interception, infiltration."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from tournament.arena import Arena
from tournament.strategy import Team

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
            if bad.any() or len(np.unique(pos)) != len(pos):
                raise ValueError(f"invalid {team.value} start positions {pos.tolist()}")
        if np.intersect1d(self.defenders, self.attackers).size:
            raise ValueError("a defender and an attacker start in the same sector")

    @property
    def active(self) -> np.ndarray:
        """Which attackers are still active."""
        return self.status == ACTIVE

    @property
    def over(self) -> bool:
        """True when no attacker is active."""
        return not self.active.any()

    def validate(self, team: Team, destinations: Any) -> np.ndarray:
        """Check a team's orders; return them as an int array or raise IllegalMove."""
        current = self.defenders if team is Team.DEFENDER else self.attackers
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
            if whole and np.all(dest == dest.round()):
                dest = dest.astype(np.int64)
            else:
                raise IllegalMove(team, f"destinations must be sector ids: {_show(destinations)}")
        dest = dest.astype(np.int64, copy=True)
        moving = np.ones(len(dest), dtype=bool) if team is Team.DEFENDER else self.active
        dest[~moving] = current[~moving]
        arena = self.arena
        off = (dest < 0) | (dest >= arena.n_sectors)
        if off.any():
            i = int(np.argmax(off))
            raise IllegalMove(team, f"unit {i}: sector {int(dest[i])} is off the grid")
        far = ~arena.is_step(current, dest)
        if far.any():
            i = int(np.argmax(far))
            raise IllegalMove(
                team, f"unit {i}: {int(current[i])} -> {int(dest[i])} is not a move to a "
                      "neighbouring sector"
            )
        blocked = arena.obstacle_mask[dest]
        if blocked.any():
            i = int(np.argmax(blocked))
            raise IllegalMove(team, f"unit {i}: sector {int(dest[i])} is an obstacle")
        if team is Team.DEFENDER:
            inside = arena.dz_mask[dest]
            if inside.any():
                i = int(np.argmax(inside))
                raise IllegalMove(
                    team, f"unit {i}: sector {int(dest[i])} is in the defense zone"
                )
        occupied = dest[moving]
        if len(np.unique(occupied)) != len(occupied):
            values, counts = np.unique(occupied, return_counts=True)
            sector = int(values[np.argmax(counts > 1)])
            units = np.flatnonzero(moving & (dest == sector)).tolist()
            raise IllegalMove(team, f"units {units} would all end in sector {sector}")
        return dest

    def advance(self, defender_orders: Any, attacker_orders: Any) -> list[Event]:
        """Validate both teams' orders, move everyone at once and apply the rules."""
        d_new = self.validate(Team.DEFENDER, defender_orders)
        a_new = self.validate(Team.ATTACKER, attacker_orders)
        d_old, a_old = self.defenders, self.attackers
        active = self.active
        self.step += 1
        events: list[Event] = []
        # After the move: an active attacker sharing a sector with a defender is intercepted.
        hit = active & np.isin(a_new, d_new)
        for i in np.flatnonzero(hit):
            d = int(np.flatnonzero(d_new == a_new[i])[0])
            events.append(Event(self.step, "interception", int(i), int(a_new[i]), d))
        if self.arena.rules.swap_intercepts:
            moved = active & ~hit & (a_new != a_old)
            for i in np.flatnonzero(moved):
                swapped = np.flatnonzero((d_new == a_old[i]) & (d_old == a_new[i]))
                if len(swapped):
                    hit[i] = True
                    events.append(Event(self.step, "interception", int(i), int(a_new[i]),
                                        int(swapped[0]), swap=True))
        entered = active & ~hit & self.arena.dz_mask[a_new]
        for i in np.flatnonzero(entered):
            events.append(Event(self.step, "infiltration", int(i), int(a_new[i])))
        self.status[hit] = INTERCEPTED
        self.status[entered] = INFILTRATED
        self.defenders = d_new
        self.attackers = a_new
        self.events.extend(events)
        return events


def _show(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
