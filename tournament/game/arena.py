"""The arena: a grid of sectors with zones, starts and rules, and the structures derived from it."""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp

from tournament.checker import Checker
from tournament.choices import CAPTURE_RULES
from tournament.errors import ArenaError
from tournament.game.graphs import hops
from tournament.sealed import shared, view

# All-pairs distance matrices are kept only up to this many sectors (int32: 64 MiB at 4,096).
ALL_PAIRS_LIMIT = 4096

_OFFSETS = {
    4: ((-1, 0), (0, -1), (0, 1), (1, 0)),
    8: ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)),
}


class derived:
    """A cached property for structures derived from an arena's content: computed once per
    content in this process, sealed (read-only buffers), and handed to each ``Arena`` object
    as views of its own. The store is keyed by the content the arena has when the value is
    first asked for, so an arena object altered by a strategy can never fill another's slot."""

    def __init__(self, func: Callable[[Any], Any]) -> None:
        self.func = func
        self.__doc__ = func.__doc__

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        try:
            return obj.__dict__[self.name]
        except KeyError:
            value = view(shared((obj.content_key(), self.name), lambda: self.func(obj)))
            obj.__dict__[self.name] = value
            return value


@dataclass(frozen=True)
class Rules:
    """Rule options of a match (docs/game.md)."""

    swap_intercepts: bool = True
    """Whether an attacker and a defender that meet half-way in one step (they swap sectors,
    or cross diagonally) count as an interception."""
    capture: str = "sector"
    """``sector``: a defender intercepts an attacker that ends a step in its sector (the
    thesis); ``adjacent``: also one that ends it in any neighbouring sector (the dlp
    project's rule). On the Cornell engine ``adjacent`` widens the capture radius to a
    neighbour's distance."""

    def to_dict(self) -> dict[str, Any]:
        """The rules as a JSON-ready dict."""
        return {"swap_intercepts": self.swap_intercepts, "capture": self.capture}


RULE_KEYS = ("swap_intercepts", "capture")
"""The rule options an arena file or a tournament may set."""


_RULE_READERS: dict[str, Callable[[Checker, Any, str], Any]] = {
    "swap_intercepts": lambda check, value, key: check.boolean(value, key),
    "capture": lambda check, value, key: check.choice(value, key, CAPTURE_RULES),
}


def read_rules(check: Checker, value: Any, key: str = "rules") -> dict[str, Any]:
    """The rule options of a file's ``rules`` table, each checked (an arena's or a
    tournament's)."""
    table = check.table(value, key)
    check.check_keys(table, RULE_KEYS, key)
    return {name: _RULE_READERS[name](check, v, f"{key}.{name}") for name, v in table.items()}


@dataclass(frozen=True)
class TeamSetup:
    """Where a team starts: explicit sectors, or a spawn region sampled by the match seed."""

    count: int
    start: tuple[int, ...] | None = None
    spawn: tuple[int, ...] | None = None
    paths: tuple[tuple[int, ...], ...] | None = None
    """Scripted paths, one per unit (attackers only); ``paths[i][0]`` is unit i's start."""

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """The start sectors of the team's units for one match."""
        if self.start is not None:
            return np.array(self.start, dtype=np.int64)
        assert self.spawn is not None
        return rng.choice(np.array(self.spawn, dtype=np.int64), size=self.count, replace=False)

    def to_dict(self) -> dict[str, Any]:
        """The setup as a JSON-ready dict."""
        out: dict[str, Any] = {"count": self.count}
        if self.start is not None:
            out["start"] = list(self.start)
        if self.spawn is not None:
            out["spawn"] = list(self.spawn)
        if self.paths is not None:
            out["paths"] = [list(p) for p in self.paths]
        return out


@dataclass(frozen=True)
class Arena:
    """A validated arena. Sector ids are row-major: ``id = row * width + col``.

    Everything derived from the geometry (neighbour matrices, distances, masks) is computed
    once, on first use, and cached on the instance.
    """

    name: str
    width: int
    height: int
    defense_zone: tuple[int, ...]
    dz_centre: int
    low_energy_zone: tuple[int, ...]
    defenders: TeamSetup
    attackers: TeamSetup
    obstacles: tuple[int, ...] = ()
    neighbourhood: int = 8
    max_steps: int = 60
    rules: Rules = field(default_factory=Rules)
    engine: dict[str, Any] = field(default_factory=dict, compare=False)
    """The engine the arena's matches are played on by default: ``{"kind": "cornell", ...}``
    (empty: the simple engine)."""
    description: str = ""
    source: str = "<memory>"

    def content_key(self) -> Hashable:
        """Everything that defines the arena's geometry, setup and rules, as they are now."""
        return (self.width, self.height, self.neighbourhood, self.obstacles, self.defense_zone,
                self.dz_centre, self.low_energy_zone, self.defenders, self.attackers,
                self.max_steps, self.rules)

    def cached(self, key: Hashable, build: Callable[[], Any]) -> Any:
        """``build()`` computed once per arena content and key in this process (structures
        other modules derive), its arrays sealed. Entries are kept apart by the code that
        builds them, so no caller can read or replace an entry another module built."""
        slot = (key, getattr(build, "__code__", build))
        views = self.__dict__.setdefault("_views", {})
        try:
            return views[slot]
        except KeyError:
            value = views[slot] = view(shared((self.content_key(), "cached", *slot), build))
            return value

    def replica(self, team: str | None = None) -> Arena:
        """A copy for one strategy in one match: new field objects and, on first use, its
        own read-only views of every derived structure, so that nothing done to the copy
        reaches the engine's arena or any other match. For ``team`` "defender" the attackers'
        scripted paths are left out: the game does not show a defender the enemy's plan."""
        attackers = dataclasses.replace(self.attackers)
        if team == "defender" and attackers.paths is not None:
            attackers = dataclasses.replace(attackers, paths=None)
        return dataclasses.replace(
            self, defenders=dataclasses.replace(self.defenders), attackers=attackers,
            rules=dataclasses.replace(self.rules), engine=copy.deepcopy(self.engine),
        )

    # -- geometry -------------------------------------------------------------------------

    @property
    def n_sectors(self) -> int:
        """Number of sectors, obstacles included."""
        return self.width * self.height

    def sector(self, row: int, col: int) -> int:
        """The id of the sector at (row, col)."""
        return row * self.width + col

    def coords(self, sector: int | np.ndarray) -> tuple[Any, Any]:
        """(row, col) of a sector id or an array of ids."""
        return np.divmod(sector, self.width)

    @derived
    def rows(self) -> np.ndarray:
        """Row of every sector."""
        return np.arange(self.n_sectors) // self.width

    @derived
    def cols(self) -> np.ndarray:
        """Column of every sector."""
        return np.arange(self.n_sectors) % self.width

    def _mask(self, ids: tuple[int, ...]) -> np.ndarray:
        mask = np.zeros(self.n_sectors, dtype=bool)
        mask[list(ids)] = True
        return mask

    @derived
    def obstacle_mask(self) -> np.ndarray:
        """True on off-limits sectors."""
        return self._mask(self.obstacles)

    @derived
    def free_mask(self) -> np.ndarray:
        """True on sectors a unit may stand on."""
        mask = ~self.obstacle_mask
        return mask

    @derived
    def dz_mask(self) -> np.ndarray:
        """True on defense-zone sectors."""
        return self._mask(self.defense_zone)

    @derived
    def lz_mask(self) -> np.ndarray:
        """True on low-energy-zone sectors."""
        return self._mask(self.low_energy_zone)

    @derived
    def defender_mask(self) -> np.ndarray:
        """True on sectors a defender may stand on (free and outside the DZ)."""
        mask = self.free_mask & ~self.dz_mask
        return mask

    @cached_property
    def dz_set(self) -> frozenset[int]:
        """The DZ sectors as a set (fast membership for single sectors)."""
        return frozenset(self.defense_zone)

    @cached_property
    def attacker_closed(self) -> frozenset[int]:
        """Sectors no attacker may enter: the obstacles."""
        return frozenset(self.obstacles)

    @cached_property
    def defender_closed(self) -> frozenset[int]:
        """Sectors no defender may enter: the obstacles and the DZ."""
        return frozenset(self.obstacles) | self.dz_set

    @cached_property
    def defender_moves(self) -> dict[int, frozenset[int]]:
        """``one_move_targets`` for defenders, filled as sectors are asked for."""
        return {}

    @cached_property
    def attacker_moves(self) -> dict[int, frozenset[int]]:
        """``one_move_targets`` for attackers, filled as sectors are asked for."""
        return {}

    def one_move_targets(self, sector: int, defender: bool) -> frozenset[int]:
        """Where a unit in ``sector`` may end one move: staying or a neighbour on the grid
        (in the arena's neighbourhood, obstacles ignored), never a sector closed to its team
        (``defender_closed``, ``attacker_closed``)."""
        known = self.defender_moves if defender else self.attacker_moves
        targets = known.get(sector)
        if targets is None:
            closed = self.defender_closed if defender else self.attacker_closed
            row, col = divmod(sector, self.width)
            targets = known[sector] = frozenset(
                s for dr, dc in ((0, 0), *_OFFSETS.get(self.neighbourhood, _OFFSETS[4]))
                if 0 <= row + dr < self.height and 0 <= col + dc < self.width
                and (s := (row + dr) * self.width + col + dc) not in closed)
        return targets

    # -- neighbour structure --------------------------------------------------------------

    @derived
    def arcs(self) -> tuple[np.ndarray, np.ndarray]:
        """(src, dst) of every ordered pair of neighbouring free sectors, sorted by src, dst."""
        srcs, dsts = [], []
        for dr, dc in _OFFSETS[self.neighbourhood]:
            r2, c2 = self.rows + dr, self.cols + dc
            ok = (r2 >= 0) & (r2 < self.height) & (c2 >= 0) & (c2 < self.width)
            src = np.flatnonzero(ok)
            dst = r2[ok] * self.width + c2[ok]
            keep = self.free_mask[src] & self.free_mask[dst]
            srcs.append(src[keep])
            dsts.append(dst[keep])
        src = np.concatenate(srcs)
        dst = np.concatenate(dsts)
        order = np.lexsort((dst, src))
        src, dst = src[order], dst[order]
        return src, dst

    @property
    def n_arcs(self) -> int:
        """Number of real neighbour pairs (directed)."""
        return len(self.arcs[0])

    def _incidence(self, ends: np.ndarray) -> sp.csr_matrix:
        data = np.ones(len(ends), dtype=np.float64)
        return sp.csr_matrix(
            (data, (ends, np.arange(len(ends)))), shape=(self.n_sectors, len(ends))
        )

    @derived
    def b_out(self) -> sp.csr_matrix:
        """B_out of (2.15): sector x arc, 1 where the arc leaves the sector."""
        return self._incidence(self.arcs[0])

    @derived
    def b_in(self) -> sp.csr_matrix:
        """B_in of (2.15): sector x arc, 1 where the arc enters the sector."""
        return self._incidence(self.arcs[1])

    @derived
    def adjacency(self) -> sp.csr_matrix:
        """Sector x sector adjacency over real neighbour pairs (no self loops)."""
        src, dst = self.arcs
        data = np.ones(len(src), dtype=np.int8)
        return sp.csr_matrix((data, (src, dst)), shape=(self.n_sectors, self.n_sectors))

    @derived
    def defender_adjacency(self) -> sp.csr_matrix:
        """Adjacency restricted to arcs a defender may use (both ends outside the DZ)."""
        src, dst = self.arcs
        keep = self.defender_mask[src] & self.defender_mask[dst]
        data = np.ones(int(keep.sum()), dtype=np.int8)
        return sp.csr_matrix(
            (data, (src[keep], dst[keep])), shape=(self.n_sectors, self.n_sectors)
        )

    @derived
    def neighbours(self) -> tuple[np.ndarray, np.ndarray]:
        """(indptr, indices) of each sector's neighbours, CSR style (self not included)."""
        adj = self.adjacency
        return adj.indptr, adj.indices

    def neighbours_of(self, sector: int) -> np.ndarray:
        """The free neighbours of a sector (self not included)."""
        indptr, indices = self.neighbours
        return indices[indptr[sector] : indptr[sector + 1]]

    def grid_gap(self, src: Any, dst: Any) -> np.ndarray:
        """Elementwise (broadcast): moves from ``src`` to ``dst`` on the open grid, obstacles
        ignored (Chebyshev distance with 8 neighbours, Manhattan with 4)."""
        r1, c1 = np.divmod(np.asarray(src), self.width)
        r2, c2 = np.divmod(np.asarray(dst), self.width)
        dr, dc = np.abs(r1 - r2), np.abs(c1 - c2)
        return np.maximum(dr, dc) if self.neighbourhood == 8 else dr + dc

    def is_step(self, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
        """Elementwise: is ``dst`` reachable from ``src`` in one move (a neighbour, or staying)?"""
        return self.grid_gap(src, dst) <= 1

    # -- distances ------------------------------------------------------------------------

    def _bfs(self, graph: sp.csr_matrix, sources: np.ndarray | list[int]) -> np.ndarray:
        return hops(graph, sources)

    @derived
    def dist_to_dz_centre(self) -> np.ndarray:
        """beta of (4.34): distance in sectors (moves) from every sector to the DZ centre."""
        # The graph is symmetric, so distance from the centre equals distance to it.
        dist = self._bfs(self.adjacency, [self.dz_centre])[0]
        return dist

    @derived
    def dist_to_dz(self) -> np.ndarray:
        """Distance in moves from every sector to the nearest DZ sector (inf if unreachable)."""
        return self._bfs_from_set(self.adjacency, np.array(self.defense_zone, dtype=np.int64))

    def _bfs_from_set(self, graph: sp.csr_matrix, sources: np.ndarray) -> np.ndarray:
        """Distance from the nearest of ``sources``: one BFS from a super-source joined to all
        of them (memory linear in the sectors; the graph is symmetric, so "from" is "to")."""
        n = self.n_sectors
        joined = sp.csr_matrix((np.ones(len(sources)), (np.full(len(sources), n), sources)),
                               shape=(n + 1, n + 1))
        padded = sp.csr_matrix((graph.data, graph.indices, np.append(graph.indptr,
                                                                      graph.indptr[-1])),
                               shape=(n + 1, n + 1))
        dist = hops((padded + joined).tocsr(), [n])[0]
        return dist[:n] - 1

    @derived
    def distance_matrix(self) -> np.ndarray:
        """All-pairs distances in moves over the full graph (inf where unreachable)."""
        return self._all_pairs(self.adjacency)

    @derived
    def defender_distance_matrix(self) -> np.ndarray:
        """All-pairs distances in moves over the defenders' graph (the DZ closed)."""
        return self._all_pairs(self.defender_adjacency)

    def _all_pairs(self, graph: sp.csr_matrix) -> np.ndarray:
        if self.n_sectors > ALL_PAIRS_LIMIT:
            raise ValueError(
                f"arena {self.name!r} has {self.n_sectors} sectors; all-pairs distances are kept "
                f"only up to {ALL_PAIRS_LIMIT}: use distances_from()"
            )
        return hops(graph)

    def distances_from(self, sources: np.ndarray, *, defenders: bool = False) -> np.ndarray:
        """Distances in moves from each source sector to every sector: shape (len(sources), n)."""
        if self.n_sectors <= ALL_PAIRS_LIMIT:
            full = self.defender_distance_matrix if defenders else self.distance_matrix
            return full[np.asarray(sources, dtype=np.int64)]
        graph = self.defender_adjacency if defenders else self.adjacency
        return self._bfs(graph, np.asarray(sources, dtype=np.int64))

    @derived
    def next_towards_dz(self) -> np.ndarray:
        """For each sector, the neighbour (or itself) on a shortest path to the DZ.

        Ties are broken by the Euclidean distance to the DZ centre, then by sector id.
        """
        src, dst = self.arcs
        free = np.flatnonzero(self.free_mask)
        src = np.concatenate([src, free])
        dst = np.concatenate([dst, free])
        cr, cc = self.coords(self.dz_centre)
        euclid = np.hypot(self.rows[dst] - cr, self.cols[dst] - cc)
        order = np.lexsort((dst, euclid, self.dist_to_dz[dst], src))
        src, dst = src[order], dst[order]
        first = np.ones(len(src), dtype=bool)
        first[1:] = src[1:] != src[:-1]
        hop = np.arange(self.n_sectors)
        hop[src[first]] = dst[first]
        return hop

    # -- description ----------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The arena's geometry and setup as a JSON-ready dict."""
        return {
            "name": self.name,
            "description": self.description,
            "width": self.width,
            "height": self.height,
            "n_sectors": self.n_sectors,
            "neighbourhood": self.neighbourhood,
            "obstacles": list(self.obstacles),
            "defense_zone": list(self.defense_zone),
            "dz_centre": self.dz_centre,
            "low_energy_zone": list(self.low_energy_zone),
            "defenders": self.defenders.to_dict(),
            "attackers": self.attackers.to_dict(),
            "max_steps": self.max_steps,
            "rules": self.rules.to_dict(),
            "engine": dict(self.engine),
        }

    @cached_property
    def digest(self) -> str:
        """A short content hash of the arena's geometry, setup and rules."""
        data = self.to_dict()
        data.pop("description")
        if data["rules"]["capture"] == "sector":  # added later: arenas of the thesis's rule
            del data["rules"]["capture"]          # keep the digests their records carry
        text = json.dumps(data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _ints(values: Any) -> tuple[int, ...]:
    return tuple(int(v) for v in values)


def _setup_from(data: dict[str, Any]) -> TeamSetup:
    paths = data.get("paths")
    return TeamSetup(
        count=int(data["count"]),
        start=None if data.get("start") is None else _ints(data["start"]),
        spawn=None if data.get("spawn") is None else _ints(data["spawn"]),
        paths=None if paths is None else tuple(_ints(p) for p in paths))


def arena_from_fields(data: dict[str, Any]) -> Arena:
    """A plain ``Arena`` from ``Arena.to_dict`` output (plain values, new objects)."""
    rules = data.get("rules") or {}
    return Arena(
        name=str(data["name"]), width=int(data["width"]), height=int(data["height"]),
        defense_zone=_ints(data["defense_zone"]), dz_centre=int(data["dz_centre"]),
        low_energy_zone=_ints(data["low_energy_zone"]),
        defenders=_setup_from(data["defenders"]), attackers=_setup_from(data["attackers"]),
        obstacles=_ints(data.get("obstacles", ())), neighbourhood=int(data["neighbourhood"]),
        max_steps=int(data["max_steps"]),
        rules=Rules(swap_intercepts=bool(rules.get("swap_intercepts", True)),
                    capture=str(rules.get("capture", "sector"))),
        engine=json.loads(json.dumps(data.get("engine") or {})),
        description=str(data.get("description", "")), source=str(data.get("source", "<memory>")))


def _fields_of(obj: Any, cls: type) -> dict[str, Any]:
    """The instance attributes of ``obj``, an instance of ``cls`` or of a subclass, read by
    ``cls``'s own descriptor: no property or ``__getattr__`` of a subclass runs."""
    if not isinstance(obj, cls):
        raise TypeError(f"{type(obj).__name__} is not a {cls.__name__}")
    return dict(cls.__dict__["__dict__"].__get__(obj))


def _plain_data(value: Any, depth: int = 0) -> Any:
    """``value`` as JSON-like data of exact built-in types (numpy arrays and scalars read as
    numbers); anything else, a subclass among them, is refused without calling its code."""
    kind = type(value)
    if depth > 6:
        raise TypeError("nested too deep")
    if value is None or kind in (bool, int, float, str):
        return value
    if kind in (list, tuple, set, frozenset):
        return [_plain_data(v, depth + 1) for v in value]
    if kind is dict:
        return {_plain_data(k, depth + 1): _plain_data(v, depth + 1) for k, v in value.items()}
    if kind is np.ndarray and value.dtype.kind in "iufb":
        return value.tolist()
    if isinstance(value, np.generic) and kind.__module__ == "numpy":
        return value.item()
    raise TypeError(f"a {kind.__name__} where plain data belongs")


def plain_arena(arena: Arena, where: str) -> Arena:
    """A plain ``Arena`` with the fields of ``arena`` (maybe of a plugin's subclass, whose
    methods and properties are never called), checked as an arena file is (the same limits,
    regions, starts, rules and engine, reachability); faults name ``where``."""
    from tournament.game.arena_file import arena_from_dict  # it builds on this module

    try:
        fields_ = _fields_of(arena, Arena)
        data: dict[str, Any] = {k: _plain_data(fields_[k]) for k in (
            "name", "width", "height", "neighbourhood", "max_steps", "description")}
        data["obstacles"] = _plain_data(fields_["obstacles"])
        data["defense_zone"] = {"sectors": _plain_data(fields_["defense_zone"]),
                                "centre": _plain_data(fields_["dz_centre"])}
        data["low_energy_zone"] = {"sectors": _plain_data(fields_["low_energy_zone"])}
        data["rules"] = _plain_data(_fields_of(fields_["rules"], Rules))
        if engine := _plain_data(fields_.get("engine") or {}):
            data["engine"] = engine
        for team in ("defenders", "attackers"):
            data[team] = {k: v for k, v in ((k, _plain_data(v)) for k, v in _fields_of(
                fields_[team], TeamSetup).items() if k in ("count", "start", "spawn", "paths"))
                if v is not None}
    except Exception as exc:
        raise ArenaError(where, None, f"not an arena's fields: {type(exc).__name__}: {exc}"
                         ) from None
    plain = arena_from_dict(data, source=where, default_name=str(data.get("name") or where))
    source = fields_.get("source")
    return dataclasses.replace(plain, source=source) if type(source) is str else plain
