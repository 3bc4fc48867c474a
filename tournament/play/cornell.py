"""A second engine like the Cornell RoboFlag simulator (thesis section 5.2, docs/engines.md).

An arbiter owns the truth: continuous positions of every robot, which attackers are active,
and the rules. It sends the state, quantised to sectors as in the simple engine, to both
teams at every integration step. Each planning period (one time unit) every team plans from
the newest state that has reached it over its network ("one step earlier" is what it
planned from the period before) and sends one order per robot: the sector to drive to.
Messages, both ways, arrive after a latency (fixed plus a uniform jitter, in planning
periods), may be dropped, and orders are limited to a number of messages per period
(bandwidth). A robot tracks the straight segment from where it is to the centre of its
latest order's sector, paced to arrive one period after the order reached it, never faster
than ``speed``; motion is integrated ``substeps`` times a period. It stops rather than enter
an obstacle, or, for a defender, the DZ.

Orders are checked as in the simple engine against what the team saw, except that a robot
may be sent farther than a neighbour: with the state lagging, a strategy's idea of where its
robots are lags too, and the robot simply drives there at its bounded speed.

The arbiter intercepts an active attacker when a defender comes within ``capture_radius``
(under the rule ``capture = "adjacent"``, within a neighbouring sector's centre);
with the rule ``swap_intercepts`` off, only at the end of each period (meeting in motion does
not count). An attacker inside a DZ sector has infiltrated. Either way it is out of play:
it finishes the move it was making, takes no more orders, and stays.

With zero latency and jitter, no drops and unlimited bandwidth, robots move in lockstep from
sector centre to sector centre, and with a capture radius under 1/sqrt(8) sector widths two
robots come that close only when they end in one sector or meet half-way: the simple
engine's rules, so both engines then play identical matches (the tests check this).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any, ClassVar

import numpy as np

from tournament.choices import DEFAULT_TIME_LIMIT, MATCH_BUDGET
from tournament.game.arena import Arena
from tournament.game.engine_options import CornellOptions
from tournament.game.record import MatchRecord
from tournament.game.rules import (
    ACTIVE,
    INFILTRATED,
    INTERCEPTED,
    Event,
    IllegalMove,
    validate_orders,
)
from tournament.game.team import Team
from tournament.play.loop import MatchStart, play_on
from tournament.play.seats import DEFAULT_MEMORY_LIMIT, Recipe, StrategyFailed
from tournament.play.strategy import Observation, Strategy, observe

_EPS = 1e-9


class _Network:
    """Messages in flight, delivered in time order (ties in the order they were sent)."""

    def __init__(self, options: CornellOptions, rng: np.random.Generator) -> None:
        self.options = options
        self.rng = rng
        self.queue: list[tuple[float, int, str, Any]] = []
        self.seq = 0
        self.counts: dict[str, dict[str, int]] = {
            team.value: {"state_sent": 0, "state_delivered": 0, "state_dropped": 0,
                         "orders_sent": 0, "orders_delivered": 0, "orders_dropped": 0,
                         "orders_over_bandwidth": 0} for team in Team}

    def send(self, now: float, team: Team, kind: str, payload: Any) -> None:
        """Put a message on the wire (it may be lost)."""
        counts = self.counts[team.value]
        counts[f"{kind}_sent"] += 1
        # Both draws are made for every message, so what one option changes does not shift
        # the random stream of the others.
        lost = self.rng.random() < self.options.drop
        delay = self.options.latency + self.options.jitter * self.rng.random()
        if lost:
            counts[f"{kind}_dropped"] += 1
            return
        heapq.heappush(self.queue, (now + delay, self.seq, kind, (team, now, payload)))
        self.seq += 1

    def due(self, now: float) -> list[tuple[str, Team, float, Any]]:
        """Every message delivered by ``now``: (kind, team, sent at, payload)."""
        out = []
        while self.queue and self.queue[0][0] <= now + _EPS:
            _, _, kind, (team, sent, payload) = heapq.heappop(self.queue)
            self.counts[team.value][f"{kind}_delivered"] += 1
            out.append((kind, team, sent, payload))
        return out


class _Robots:
    """True continuous positions of one team's robots, their orders and pace."""

    def __init__(self, arena: Arena, team: Team, sectors: np.ndarray) -> None:
        self.arena = arena
        self.team = team
        r, c = arena.coords(np.asarray(sectors, dtype=np.int64))
        self.pos = np.stack([r, c], axis=1).astype(np.float64)
        self.target = self.pos.copy()
        self.pace = np.zeros(len(sectors))
        self.order_sent = np.full(len(sectors), -np.inf)
        closed = arena.obstacle_mask | (arena.dz_mask if team is Team.DEFENDER else False)
        self.closed = closed.reshape(arena.height, arena.width)

    def order(self, unit: int, sector: int, sent: float, speed: float) -> None:
        """A delivered order: drive to the sector's centre, arriving one period from now."""
        if sent < self.order_sent[unit]:
            return  # an older order overtaken by a newer one: ignore it
        self.order_sent[unit] = sent
        self.target[unit] = divmod(int(sector), self.arena.width)
        self.pace[unit] = min(speed, float(np.hypot(*(self.target[unit] - self.pos[unit]))))

    def step(self, dt: float, moving: np.ndarray) -> None:
        """Advance ``dt`` periods; a robot stops rather than enter a closed sector."""
        delta = self.target - self.pos
        dist = np.hypot(delta[:, 0], delta[:, 1])
        reach = np.minimum(self.pace * dt, dist)
        with np.errstate(invalid="ignore", divide="ignore"):
            step = np.where(dist[:, None] > _EPS, delta * (reach / dist)[:, None], 0.0)
        new = self.pos + step
        for i in np.flatnonzero(moving & (reach > 0)):
            if self._inside_closed(new[i]):
                continue
            self.pos[i] = new[i]
        arrived = np.hypot(*(self.target - self.pos).T) <= _EPS
        self.pos[arrived] = self.target[arrived]

    def _inside_closed(self, p: np.ndarray) -> bool:
        r, c = math.floor(p[0] + 0.5), math.floor(p[1] + 0.5)
        if not (0 <= r < self.arena.height and 0 <= c < self.arena.width):
            return True
        return bool(self.closed[r, c]) and max(abs(p[0] - r), abs(p[1] - c)) < 0.5 - _EPS

    def sectors(self) -> np.ndarray:
        """The sector each robot is in (the nearest centre; never a closed one)."""
        out = np.empty(len(self.pos), dtype=np.int64)
        w = self.arena.width
        for i, (r, c) in enumerate(self.pos):
            best = (math.floor(r + 0.5), math.floor(c + 0.5))
            if self.closed[best]:
                corners = [(math.floor(r) + dr, math.floor(c) + dc)
                           for dr in (0, 1) for dc in (0, 1)]
                corners = [q for q in corners if 0 <= q[0] < self.arena.height
                           and 0 <= q[1] < w and not self.closed[q]]
                if corners:
                    best = min(corners, key=lambda q: (q[0] - r) ** 2 + (q[1] - c) ** 2)
            out[i] = best[0] * w + best[1]
        return out


class CornellMatch:
    """The arbiter of one Cornell-engine match (``tournament.play.loop.Match``), advanced a
    planning period at a time: ``observe`` starts a period and says what each team sees,
    ``order`` checks and takes a team's orders, ``advance`` sends them and moves the robots
    through the period."""

    kind: ClassVar[str] = "cornell"

    def __init__(self, arena: Arena, begin: MatchStart, options: CornellOptions, *,
                 keep_trajectories: bool = True) -> None:
        self.arena, self.options, self.keep_trajectories = arena, options, keep_trajectories
        self.max_steps = begin.max_steps
        d_start, a_start = begin.defenders, begin.attackers
        self.robots = {Team.DEFENDER: _Robots(arena, Team.DEFENDER, d_start),
                       Team.ATTACKER: _Robots(arena, Team.ATTACKER, a_start)}
        self.status = np.zeros(len(a_start), dtype=np.int8)
        self.net = _Network(options, begin.network_rng)
        # What each team last heard: (positions of both teams, active attackers), and when
        # that state was sent; and what it planned from at its previous planning instant.
        self.heard = {t: (d_start.copy(), a_start.copy(), self.status == ACTIVE) for t in Team}
        self.heard_at = {t: 0.0 for t in Team}
        self.before = dict(self.heard)
        self.defender_positions = [d_start.tolist()]
        self.attacker_positions = [a_start.tolist()]
        self.trajectories: dict[str, list] = {
            t.value: [self.robots[t].pos.round(4).tolist()] for t in Team}
        self.events: list[Event] = []
        self.step = 0
        self.views: dict[Team, tuple[np.ndarray, np.ndarray]] = {}
        self.orders: dict[Team, tuple[np.ndarray, np.ndarray]] = {}
        self.seen: dict[Team, Observation] = {}

    @classmethod
    def start(cls, arena: Arena, begin: MatchStart, params: Mapping[str, Any], *,
              keep_trajectories: bool = True) -> CornellMatch:
        """The match before its first period, on the network and robots ``params`` describe
        (``CornellOptions``' fields)."""
        return cls(arena, begin, CornellOptions(**params), keep_trajectories=keep_trajectories)

    @property
    def over(self) -> bool:
        """No attacker is active (by the arbiter's truth)."""
        return not (self.status == ACTIVE).any()

    def _deliver(self, now: float) -> None:
        for kind, team, sent, payload in self.net.due(now):
            if kind == "state":
                if sent >= self.heard_at[team]:
                    self.heard[team], self.heard_at[team] = payload, sent
            else:
                unit, sector = payload
                moving = self.status[unit] == ACTIVE if team is Team.ATTACKER else True
                if moving:
                    self.robots[team].order(unit, sector, sent, self.options.speed)

    def _broadcast(self, now: float) -> None:
        """The arbiter sends the true state, quantised to sectors, to both teams."""
        truth = (self.robots[Team.DEFENDER].sectors(), self.robots[Team.ATTACKER].sectors(),
                 self.status == ACTIVE)
        for team in Team:
            self.net.send(now, team, "state", truth)

    def _target_sector(self, team: Team, unit: int) -> int:
        r, c = self.robots[team].target[unit]
        return round(r) * self.arena.width + round(c)

    def _capture(self, now_step: int) -> None:
        d_pos = self.robots[Team.DEFENDER].pos
        a_pos = self.robots[Team.ATTACKER].pos
        radius = self.options.capture_radius
        if self.arena.rules.capture == "adjacent":  # a neighbour's centre is this far
            radius = max(radius, math.sqrt(2.0) if self.arena.neighbourhood == 8 else 1.0)
        for i in np.flatnonzero(self.status == ACTIVE):
            gap = np.hypot(*(d_pos - a_pos[i]).T)
            if gap.min() <= radius + _EPS:
                d = int(np.argmin(gap))
                sector = self._target_sector(Team.ATTACKER, int(i))
                self.events.append(Event(now_step, "interception", int(i), sector, d,
                                         swap=self._target_sector(Team.DEFENDER, d) != sector))
                self.status[i] = INTERCEPTED

    def _infiltrate(self, now_step: int) -> None:
        a, w = self.robots[Team.ATTACKER], self.arena.width
        for i in np.flatnonzero(self.status == ACTIVE):
            r, c = a.pos[i]
            rr, cc = math.floor(r + 0.5), math.floor(c + 0.5)
            inside = max(abs(r - rr), abs(c - cc)) < 0.5 - _EPS
            if inside and self.arena.dz_mask[rr * w + cc]:
                self.events.append(Event(now_step, "infiltration", int(i),
                                         self._target_sector(Team.ATTACKER, int(i))))
                self.status[i] = INFILTRATED

    def observe(self) -> dict[Team, Observation]:
        """Start a period: the state goes out, what has arrived is delivered, and each team
        sees the newest state that reached it."""
        now = float(self.step)
        self._broadcast(now)
        self._deliver(now)
        seen: dict[Team, Observation] = {}
        for team in Team:
            d_seen, a_seen, active_seen = self.heard[team]
            d_prev, a_prev, _ = self.before[team]
            all_on = np.ones(len(d_seen), dtype=bool)
            if team is Team.DEFENDER:
                self.views[team] = d_seen, all_on
                seen[team] = observe(self.step, d_seen, all_on, a_seen, active_seen, a_prev,
                                     d_prev)
            else:
                self.views[team] = a_seen, active_seen
                seen[team] = observe(self.step, a_seen, active_seen, d_seen, all_on, d_prev,
                                     a_prev)
        for team in Team:
            self.before[team] = self.heard[team]  # next period's "one step earlier"
        self.orders = {}
        self.seen = seen
        return seen

    def final_view(self) -> dict[Team, Observation]:
        """What each team saw at the start of the last period: no newer state reaches it."""
        return self.seen

    def order(self, team: Team, dest: Any) -> None:
        """A team's orders for this period, checked against what it saw; an illegal order is
        the team's fault (``StrategyFailed``)."""
        own, own_active = self.views[team]  # the engine's copy, not the strategy's
        try:
            valid = validate_orders(self.arena, team, own, own_active, dest, one_move=False)
        except IllegalMove as exc:
            raise StrategyFailed(team, "illegal_move", f"{team.value}: {exc}") from None
        self.orders[team] = (np.array(valid), own_active)

    def advance(self) -> list[Event]:
        """Send this period's orders (within the bandwidth) and move every robot through the
        period; returns the period's events."""
        now, options, sub = float(self.step), self.options, self.options.substeps
        first = len(self.events)
        for team in Team:
            if team not in self.orders:
                continue
            dest, active = self.orders[team]
            units = np.flatnonzero(active)
            limit = options.bandwidth or len(units)
            rotate = self.step % max(len(units), 1)
            ranked = np.roll(units, -rotate)
            for k, unit in enumerate(ranked):
                if k >= limit:
                    self.net.counts[team.value]["orders_over_bandwidth"] += 1
                    continue
                self.net.send(now, team, "orders", (int(unit), int(dest[unit])))
        self._deliver(now)
        self.step += 1
        for s in range(1, sub + 1):
            self._deliver(now + (s - 1) / sub)  # what has arrived by the start of this substep
            for team in Team:
                # Every robot moves: one that is out of play finishes the move it was making
                # (it gets no new orders) and then stays.
                self.robots[team].step(1.0 / sub, np.ones(len(self.robots[team].pos),
                                                          dtype=bool))
            if self.arena.rules.swap_intercepts or s == sub:
                self._capture(self.step)
            self._infiltrate(self.step)
            if s < sub:
                self._broadcast(now + s / sub)
            if self.keep_trajectories:
                for team in Team:
                    self.trajectories[team.value].append(
                        self.robots[team].pos.round(4).tolist())
        self.defender_positions.append(self.robots[Team.DEFENDER].sectors().tolist())
        self.attacker_positions.append(self.robots[Team.ATTACKER].sectors().tolist())
        return self.events[first:]

    def record(self) -> dict[str, Any]:
        """The engine's fields of the record; ``extra``: the options, message counts and
        (when kept) continuous trajectories."""
        extra: dict[str, Any] = {"options": asdict(self.options), "messages": self.net.counts}
        if self.keep_trajectories:
            extra["trajectories"] = self.trajectories
        return {"engine": self.kind, "steps": self.step,
                "defender_positions": self.defender_positions,
                "attacker_positions": self.attacker_positions,
                "events": list(self.events), "extra": extra}


def play_cornell(
    arena: Arena,
    defender: Strategy | Recipe,
    attacker: Strategy | Recipe,
    seed: int,
    options: CornellOptions | None = None,
    *,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    max_steps: int | None = None,
    keep_trajectories: bool = True,
    isolation: str = "none",
    memory_limit: int | None = DEFAULT_MEMORY_LIMIT,
    match_budget: float | None = MATCH_BUDGET,
) -> MatchRecord:
    """Play one match on the Cornell engine (``play_on`` with ``CornellMatch``); the record
    is the simple engine's, plus ``extra``: options, message counts and (unless told not to)
    continuous trajectories."""
    return play_on(CornellMatch, arena, defender, attacker, seed,
                   asdict(options or CornellOptions()), time_limit=time_limit,
                   max_steps=max_steps, keep_trajectories=keep_trajectories,
                   isolation=isolation, memory_limit=memory_limit, match_budget=match_budget)
