"""The match record: everything a match produced, serialisable to JSON and back losslessly."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from tournament.errors import SpecError
from tournament.files import load_json
from tournament.game.rules import Event

FORMAT_VERSION = 1

STATUSES = ("normal", "illegal_move", "strategy_error", "timeout", "crash")
"""How a match ended: played to its end, or stopped by one team's fault (``crash``: the
strategy's process died)."""

FORFEIT_RULE = (
    "A match that a team's fault ends is scored as the worst that team could have been "
    "left with: a defender at fault is charged every attacker still active as an "
    "infiltration; an attacker at fault scores nothing more, and every attacker of its "
    "still active counts as intercepted. The raw figures stay in the record (outcome.raw)."
)
"""The forfeit rule: a fault never improves the score of the side at fault."""


def forfeit(at_fault: str | None, infiltrations: int, interceptions: int, active: int
            ) -> tuple[int, int, int]:
    """(infiltrations, interceptions, active) as scored under ``FORFEIT_RULE``."""
    if at_fault == "defender":
        return infiltrations + active, interceptions, 0
    if at_fault == "attacker":
        return infiltrations, interceptions + active, 0
    return infiltrations, interceptions, active


class Figures(dict):
    """One step's figures (JSON-ready, as the engine cleaned them) with their JSON text,
    made once, when the engine measured their size: ``record_json`` writes it as it is."""

    __slots__ = ("json",)

    def __init__(self, figures: dict[str, Any], text: str) -> None:
        super().__init__(figures)
        self.json = text


def _figures_json(figures: Any) -> str | None:
    """``json.dumps`` of a record's figures from each step's own text; None where a step
    has none (then the record is written as a whole)."""
    if type(figures) is not dict:
        return None
    teams = []
    for team, steps in figures.items():
        if type(team) is not str or type(steps) is not list:
            return None
        texts = []
        for step in steps:
            if type(step) is Figures:
                texts.append(step.json)
            elif type(step) is dict and not step:
                texts.append("{}")
            else:
                return None
        teams.append(f"{json.dumps(team)}: [{', '.join(texts)}]")
    return "{" + ", ".join(teams) + "}"


def record_json(data: dict[str, Any]) -> str:
    """``json.dumps(data)`` of a record's dict (``MatchRecord.to_dict``), its figures spliced
    in from each step's text where the engine kept it (``Figures``)."""
    keys = list(data)
    figures = _figures_json(data.get("figures"))
    if figures is None or keys[0] == "figures" or keys[-1] == "figures":
        return json.dumps(data)
    at = keys.index("figures")
    before = json.dumps({k: data[k] for k in keys[:at]})
    after = json.dumps({k: data[k] for k in keys[at + 1:]})
    return f'{before[:-1]}, "figures": {figures}, {after[1:]}'


@dataclass(frozen=True)
class Outcome:
    """The outcome figures of docs/game.md, derived from a record: infiltrations,
    interceptions and active attackers as scored (``FORFEIT_RULE``), the raw ones in ``raw``."""

    infiltrations: int
    interceptions: int
    active_attackers: int
    steps: int
    attacker_path_lengths: list[float]
    """Euclidean length of each attacker's path, in sector widths (a diagonal move is sqrt 2)."""
    attacker_moves: list[int]
    """Moves (steps that changed sector) of each attacker."""
    defender_distance: list[float]
    """Euclidean distance travelled by each defender, in sector widths."""
    defender_moves: list[int]
    planning_mean_s: dict[str, float]
    """Mean planning wall time per step, per team."""
    planning_max_s: dict[str, float]
    forfeited: int = 0
    """Attackers the forfeit rule scored (active when the team at fault ended the match)."""
    raw: dict[str, int] = field(default_factory=dict)
    """What the board showed when the match ended: infiltrations, interceptions, active."""

    def to_dict(self) -> dict[str, Any]:
        """The outcome as a JSON-ready dict (as ``dataclasses.asdict`` makes it, without its
        deep copies: the fields are numbers, and lists and dicts of numbers)."""
        out = dict(self.__dict__)
        for key, value in out.items():
            if type(value) is list or type(value) is dict:
                out[key] = value.copy()
        return out


@dataclass
class MatchRecord:
    """One match: its identity, how it ended, every unit's path and the per-step figures."""

    arena: str
    arena_digest: str
    width: int
    defender: str
    attacker: str
    seed: int
    rules: dict[str, Any]
    max_steps: int
    time_limit: float | None
    status: str
    end: str
    """``all_inactive``, ``max_steps``, or the status when a team was at fault."""
    message: str | None
    at_fault: str | None
    steps: int
    defender_positions: list[list[int]]
    """Per step (0..steps), the sector of each defender."""
    attacker_positions: list[list[int]]
    """Per step (0..steps), the sector of each attacker."""
    events: list[Event]
    planning_time: dict[str, list[float]]
    """Engine-measured wall time of each ``step`` call, per team, in seconds."""
    figures: dict[str, list[dict[str, Any]]]
    """What each team's strategy reported about each of its steps."""
    engine: str = "simple"
    oracle: list[str] = field(default_factory=list)
    """The teams granted the enemy's script (``oracle = true`` in the tournament entry)."""
    versions: dict[str, str] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
    """What another engine keeps besides (the Cornell engine: trajectories, messages)."""

    # -- derived --------------------------------------------------------------------------

    @property
    def outcome(self) -> Outcome:
        """The outcome figures, computed from the record."""
        inter = sum(e.kind == "interception" for e in self.events)
        infil = sum(e.kind == "infiltration" for e in self.events)
        n_att = len(self.attacker_positions[0])
        (a_len, a_moves), (d_len, d_moves) = _path_figures(
            self.attacker_positions, self.defender_positions, self.width)
        mean = {t: (math.fsum(v) / len(v) if v else 0.0) for t, v in self.planning_time.items()}
        peak = {t: (float(max(v)) if v else 0.0) for t, v in self.planning_time.items()}
        active = n_att - inter - infil
        scored = forfeit(self.at_fault, infil, inter, active)
        return Outcome(
            infiltrations=scored[0],
            interceptions=scored[1],
            active_attackers=scored[2],
            steps=self.steps,
            attacker_path_lengths=a_len,
            attacker_moves=a_moves,
            defender_distance=d_len,
            defender_moves=d_moves,
            planning_mean_s=mean,
            planning_max_s=peak,
            forfeited=active - scored[2],
            raw={"infiltrations": infil, "interceptions": inter, "active_attackers": active},
        )

    def attacker_status(self, step: int | None = None) -> list[str]:
        """Each attacker's state (active, intercepted, infiltrated) after ``step`` (or the end)."""
        step = self.steps if step is None else step
        status = ["active"] * len(self.attacker_positions[0])
        for e in self.events:
            if e.step <= step:
                status[e.attacker] = "intercepted" if e.kind == "interception" else "infiltrated"
        return status

    # -- serialisation --------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The record as a JSON-ready dict (the outcome included, for readers' convenience)."""
        out: dict[str, Any] = {"format": FORMAT_VERSION}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = [e.to_dict() for e in value] if f.name == "events" else value
        out["outcome"] = self.outcome.to_dict()
        return out

    def to_json(self, **kwargs: Any) -> str:
        """The record as JSON text."""
        return json.dumps(self.to_dict(), **kwargs)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> MatchRecord:
        """Rebuild a record from ``to_dict`` output (the derived outcome is ignored)."""
        version = data.get("format")
        if version != FORMAT_VERSION:
            raise ValueError(f"match record format {version!r} is not {FORMAT_VERSION}")
        names = {f.name for f in fields(cls)}
        missing = names - set(data) - {"engine", "oracle", "versions", "extra"}
        if missing:
            raise ValueError(f"match record lacks {', '.join(sorted(missing))}")
        kwargs = {k: data[k] for k in names if k in data}
        kwargs["events"] = [Event.from_dict(e) for e in data["events"]]
        return cls(**kwargs)

    @classmethod
    def from_json(cls, text: str) -> MatchRecord:
        """Rebuild a record from JSON text."""
        return cls.from_dict(json.loads(text))


def _path_figures(first: list[list[int]], second: list[list[int]], width: int
                  ) -> tuple[tuple[list[float], list[int]], tuple[list[float], list[int]]]:
    """For two teams' positions (per step, then per unit): each unit's Euclidean path length,
    in sector widths, and its moves; both in one pass of numpy where each team has two units
    or more (numpy sums one unit's column pairwise, several in order: as each team alone)."""
    a, b = np.asarray(first, dtype=np.int64), np.asarray(second, dtype=np.int64)
    if a.ndim != 2 or b.ndim != 2 or len(a) != len(b) or len(a) < 2 or min(
            a.shape[1], b.shape[1]) < 2:
        return _one_path_figures(a, width), _one_path_figures(b, width)
    n = a.shape[1]
    # each team's array apart first: a team's ragged rows fail as its own pass fails
    rows, cols = np.divmod(np.concatenate((a, b), axis=1), width)
    dr, dc = rows[1:] - rows[:-1], cols[1:] - cols[:-1]
    step = np.sqrt(dr * dr + dc * dc)
    lengths = np.round(step.sum(axis=0), 12).tolist()
    moves = np.count_nonzero(step, axis=0).tolist()
    assert all(math.isfinite(x) for x in lengths)
    return (lengths[:n], moves[:n]), (lengths[n:], moves[n:])


def _one_path_figures(positions: list[list[int]] | np.ndarray, width: int
                      ) -> tuple[list[float], list[int]]:
    pos = np.asarray(positions, dtype=np.int64)
    if len(pos) < 2:
        n = pos.shape[1] if pos.ndim == 2 else 0
        return [0.0] * n, [0] * n
    rows, cols = np.divmod(pos, width)
    dr, dc = np.diff(rows, axis=0), np.diff(cols, axis=0)
    step = np.sqrt(dr * dr + dc * dc)
    lengths = np.round(step.sum(axis=0), 12).tolist()
    moves = np.count_nonzero(step, axis=0).tolist()
    assert all(math.isfinite(x) for x in lengths)
    return lengths, moves


_RECORD_TYPES: dict[str, tuple[type, ...]] = {
    "arena": (str,), "arena_digest": (str,), "width": (int,), "defender": (str,),
    "attacker": (str,), "seed": (int,), "rules": (dict,), "max_steps": (int,),
    "time_limit": (int, float, type(None)), "status": (str,), "end": (str,),
    "message": (str, type(None)), "at_fault": (str, type(None)), "steps": (int,),
    "defender_positions": (list,), "attacker_positions": (list,), "events": (list,),
    "planning_time": (dict,), "figures": (dict,), "engine": (str,), "oracle": (list,),
    "versions": (dict,), "extra": (dict,),
}
_EVENT_TYPES: dict[str, tuple[type, ...]] = {
    "step": (int,), "kind": (str,), "attacker": (int,), "sector": (int,),
    "defender": (int, type(None)), "swap": (bool,),
}


def _is(value: Any, types: tuple[type, ...]) -> bool:
    return isinstance(value, types) and not (isinstance(value, bool) and bool not in types)


def record_from_data(data: Any, where: str) -> MatchRecord:
    """A record from parsed JSON, every field's type checked; faults name ``where`` and the
    key."""
    def fail(key: str, fault: str) -> SpecError:
        return SpecError(f"{where}: {key}: {fault}" if key else f"{where}: {fault}")

    if not isinstance(data, dict):
        raise fail("", "is not a match record (a JSON object)")
    if data.get("format") != FORMAT_VERSION:
        raise fail("format", f"must be {FORMAT_VERSION}, not {data.get('format')!r}")
    for key, types in _RECORD_TYPES.items():
        if key not in data:
            if key in ("engine", "oracle", "versions", "extra"):
                continue
            raise fail(key, "is missing")
        if not _is(data[key], types):
            raise fail(key, f"has the wrong type ({type(data[key]).__name__})")
    if data["width"] < 1 or data["steps"] < 0:
        raise fail("width" if data["width"] < 1 else "steps", "must be positive")
    for key in ("defender_positions", "attacker_positions"):
        rows = data[key]
        if len(rows) != data["steps"] + 1:
            raise fail(key, f"must have steps + 1 = {data['steps'] + 1} rows, not {len(rows)}")
        widths = {len(r) if isinstance(r, list) else -1 for r in rows}
        if len(widths) != 1 or -1 in widths or not all(
                _is(s, (int,)) and s >= 0 for r in rows for s in r):
            raise fail(key, "must be rows of equally many sector ids")
    for i, event in enumerate(data["events"]):
        if not isinstance(event, dict) or set(event) != set(_EVENT_TYPES) or not all(
                _is(event[k], t) for k, t in _EVENT_TYPES.items()):
            raise fail(f"events[{i}]", "is not an event (step, kind, attacker, sector, "
                                       "defender, swap)")
    try:
        return MatchRecord.from_dict(data)
    except (TypeError, ValueError) as exc:
        raise fail("", f"is not a match record: {exc}") from None


def load_record(path: Any) -> MatchRecord:
    """Read a match record JSON file (``tournament play --json``)."""
    return record_from_data(load_json(path, "record"), str(path))
