"""Reading and validating arena files (TOML); every fault names the file, the key and the fault."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tournament.checker import Checker, is_int, kind_of
from tournament.errors import ArenaError, SpecError
from tournament.files import parse_toml, read_text
from tournament.game.arena import Arena, Rules, TeamSetup, read_rules
from tournament.game.engine_options import read_engine
from tournament.limits import MAX_STEPS

MAX_SECTORS = 250_000

_TOP_KEYS = {
    "name": "a string",
    "description": "a string",
    "width": "an integer",
    "height": "an integer",
    "neighbourhood": "4 or 8",
    "max_steps": "an integer",
    "obstacles": "a sector set",
    "defense_zone": "a table",
    "low_energy_zone": "a table",
    "defenders": "a table",
    "attackers": "a table",
    "rules": "a table",
    "engine": "a table",
}
_DZ_KEYS = {"sectors", "centre"}
_LZ_KEYS = {"sectors", "ring"}
_TEAM_KEYS = {
    "defenders": {"count", "start", "spawn"},
    "attackers": {"count", "start", "spawn", "paths"},
}
_REQUIRED = ("width", "height", "defense_zone", "defenders", "attackers")


def load_arena_file(path: str | Path) -> Arena:
    """Load and validate an arena from a TOML file."""
    path = Path(path)
    try:
        text = read_text(path, "arena")
    except SpecError as exc:
        raise ArenaError(str(path), None, str(exc).split(": ", 1)[1]) from None
    return arena_from_text(text, source=str(path), default_name=path.stem)


def arena_from_text(text: str, *, source: str, default_name: str) -> Arena:
    """Parse and validate an arena given as TOML text."""
    try:
        data = parse_toml(text, source)
    except SpecError as exc:
        raise ArenaError(source, None, str(exc).split(": ", 1)[1]) from None
    return arena_from_dict(data, source=source, default_name=default_name)


def arena_from_dict(data: dict[str, Any], *, source: str, default_name: str) -> Arena:
    """Validate an arena given as parsed TOML and build it."""
    return _Loader(data, source, default_name).build()


def within(mask: np.ndarray, moves: int, *, eight: bool) -> np.ndarray:
    """The cells of a grid within ``moves`` moves of a cell of ``mask`` (a 2-D boolean grid),
    by 8-neighbour (chessboard distance) or 4-neighbour (taxicab) moves: ``mask`` grown one
    ring a time, as scipy.ndimage's distance transform would say, without loading it."""
    out = mask.copy()
    for _ in range(min(moves, sum(out.shape))):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        rows = grown if eight else out  # chessboard: the vertical growth grows sideways too
        grown[:, 1:] |= rows[:, :-1]
        grown[:, :-1] |= rows[:, 1:]
        if np.array_equal(grown, out):
            break
        out = grown
    return out


class _Loader(Checker):
    """An arena file's checks: the shared readers (``tournament.checker``) and the arena's
    own (sectors, regions, teams, reachability)."""

    def __init__(self, data: dict[str, Any], source: str, default_name: str) -> None:
        super().__init__(source, ArenaError)
        self.data = data
        self.default_name = default_name
        self.width = 0
        self.height = 0

    # -- sectors --------------------------------------------------------------------------

    def label(self, sector: int) -> str:
        row, col = divmod(sector, self.width)
        return f"{sector} [{row}, {col}]"

    def sector_ref(self, value: Any, key: str) -> int:
        """One sector: an id, or [row, col]."""
        n = self.width * self.height
        if isinstance(value, bool):
            raise self.fail(key, "must be a sector id or [row, col], not a boolean")
        if isinstance(value, int):
            if not 0 <= value < n:
                raise self.fail(key, f"sector {value} is off the grid (ids 0-{n - 1})")
            return value
        if isinstance(value, list) and len(value) == 2 and all(is_int(v) for v in value):
            row, col = value
            if not (0 <= row < self.height and 0 <= col < self.width):
                raise self.fail(key, f"sector [{row}, {col}] is off the {self.grid_text()}")
            return row * self.width + col
        raise self.fail(key, f"must be a sector id or [row, col], not {kind_of(value)}")

    def grid_text(self) -> str:
        return (
            f"{self.width} x {self.height} grid (rows 0-{self.height - 1}, "
            f"cols 0-{self.width - 1})"
        )

    def sector_list(self, value: Any, key: str) -> list[int]:
        """An ordered list of single sectors (ids or [row, col])."""
        if not isinstance(value, list):
            raise self.fail(key, f"must be a list of sectors, not {kind_of(value)}")
        return [self.sector_ref(v, f"{key}[{i}]") for i, v in enumerate(value)]

    def sector_set(self, value: Any, key: str) -> np.ndarray:
        """A set of sectors: a list of ids, [row, col] pairs, rectangles and border rings."""
        if not isinstance(value, list):
            raise self.fail(key, f"must be a list of sectors or regions, not {kind_of(value)}")
        parts: list[np.ndarray] = []
        for i, item in enumerate(value):
            where = f"{key}[{i}]"
            if isinstance(item, dict):
                parts.append(self.region(item, where))
            else:
                parts.append(np.array([self.sector_ref(item, where)]))
        if not parts:
            return np.zeros(0, dtype=np.int64)
        return np.unique(np.concatenate(parts)).astype(np.int64)

    def region(self, item: dict[str, Any], key: str) -> np.ndarray:
        rows = np.arange(self.width * self.height) // self.width
        cols = np.arange(self.width * self.height) % self.width
        if "border" in item:
            self.check_keys(item, {"border"}, key)
            k = self.integer(item["border"], f"{key}.border", minimum=1)
            ring = (
                (rows < k) | (rows >= self.height - k) | (cols < k) | (cols >= self.width - k)
            )
            return np.flatnonzero(ring)
        self.check_keys(item, {"rows", "cols"}, key)
        bounds = []
        for axis, limit in (("rows", self.height), ("cols", self.width)):
            if axis not in item:
                raise self.fail(key, f"a region needs 'rows' and 'cols' (or 'border'); '{axis}' "
                                     "is missing")
            span = item[axis]
            where = f"{key}.{axis}"
            if not (isinstance(span, list) and len(span) == 2 and all(is_int(v) for v in span)):
                raise self.fail(where, f"must be [first, last], not {kind_of(span)}")
            lo, hi = span
            if lo > hi:
                raise self.fail(where, f"first ({lo}) is after last ({hi})")
            if lo < 0 or hi >= limit:
                raise self.fail(where, f"[{lo}, {hi}] is off the {self.grid_text()}")
            bounds.append((lo, hi))
        (r0, r1), (c0, c1) = bounds
        return np.flatnonzero((rows >= r0) & (rows <= r1) & (cols >= c0) & (cols <= c1))

    # -- the whole file -------------------------------------------------------------------

    def build(self) -> Arena:
        data = self.data
        self.check_keys(data, _TOP_KEYS)
        self.require(data, _REQUIRED)
        name = self.string(data.get("name", self.default_name), "name", blank=False).strip()
        description = self.string(data.get("description", ""), "description")
        n = self.grid()
        neighbourhood = data.get("neighbourhood", 8)
        if isinstance(neighbourhood, bool) or neighbourhood not in (4, 8):
            raise self.fail("neighbourhood", f"must be 4 or 8, not {neighbourhood!r}")
        max_steps = self.integer(data.get("max_steps", 60), "max_steps", minimum=1,
                                 maximum=MAX_STEPS)

        obstacles = self.sector_set(data.get("obstacles", []), "obstacles")
        obstacle_mask = np.zeros(n, dtype=bool)
        obstacle_mask[obstacles] = True

        dz, centre = self.defense_zone(obstacle_mask)
        dz_mask = np.zeros(n, dtype=bool)
        dz_mask[dz] = True
        lz = self.low_energy_zone(obstacle_mask, dz_mask, dz, neighbourhood)

        rules = Rules(**read_rules(self, data.get("rules", {})))

        engine: dict[str, Any] = {}
        if "engine" in data:
            kind, params = read_engine(self, self.table(data["engine"], "engine"))
            engine = {"kind": kind, **params} if kind != "simple" else {}

        defenders = self.team("defenders", obstacle_mask, dz_mask)
        attackers = self.team("attackers", obstacle_mask, dz_mask)
        self.check_overlap(defenders, attackers)

        arena = Arena(
            name=name,
            width=self.width,
            height=self.height,
            defense_zone=tuple(int(s) for s in dz),
            dz_centre=int(centre),
            low_energy_zone=tuple(int(s) for s in lz),
            defenders=defenders,
            attackers=attackers,
            obstacles=tuple(int(s) for s in obstacles),
            neighbourhood=int(neighbourhood),
            max_steps=max_steps,
            rules=rules,
            engine=engine,
            description=description,
            source=self.source,
        )
        self.check_reachable(arena)
        if attackers.paths is not None:
            self.check_paths(arena)
        return arena

    def grid(self) -> int:
        """Read the grid's width and height; its number of sectors."""
        self.width = self.integer(self.data["width"], "width", minimum=1)
        self.height = self.integer(self.data["height"], "height", minimum=1)
        n = self.width * self.height
        if n > MAX_SECTORS:
            raise self.fail("width", f"{self.width} x {self.height} = {n} sectors is more than "
                                     f"the {MAX_SECTORS} supported")
        if n < 2:
            raise self.fail("width", "an arena needs at least 2 sectors")
        return n

    def defense_zone(self, obstacle_mask: np.ndarray) -> tuple[np.ndarray, int]:
        table = self.table(self.data["defense_zone"], "defense_zone")
        self.check_keys(table, _DZ_KEYS, "defense_zone")
        self.require(table, ["sectors"], "defense_zone")
        dz = self.sector_set(table["sectors"], "defense_zone.sectors")
        if len(dz) == 0:
            raise self.fail("defense_zone.sectors", "the defense zone has no sector")
        blocked = dz[obstacle_mask[dz]]
        if len(blocked):
            raise self.fail(
                "defense_zone.sectors", f"sector {self.label(blocked[0])} is also an obstacle"
            )
        if "centre" in table:
            centre = self.sector_ref(table["centre"], "defense_zone.centre")
            if centre not in set(dz.tolist()):
                raise self.fail(
                    "defense_zone.centre", f"sector {self.label(centre)} is not in the defense zone"
                )
        else:
            rows, cols = np.divmod(dz, self.width)
            d2 = (rows - rows.mean()) ** 2 + (cols - cols.mean()) ** 2
            centre = int(dz[np.argmin(d2)])
        return dz, centre

    def low_energy_zone(
        self, obstacle_mask: np.ndarray, dz_mask: np.ndarray, dz: np.ndarray, neighbourhood: int
    ) -> np.ndarray:
        table = self.table(self.data.get("low_energy_zone", {"ring": 1}), "low_energy_zone")
        self.check_keys(table, _LZ_KEYS, "low_energy_zone")
        if "sectors" in table and "ring" in table:
            raise self.fail("low_energy_zone", "give either 'sectors' or 'ring', not both")
        if "sectors" in table:
            lz = self.sector_set(table["sectors"], "low_energy_zone.sectors")
            for mask, what in ((obstacle_mask, "an obstacle"), (dz_mask, "in the defense zone")):
                bad = lz[mask[lz]]
                if len(bad):
                    raise self.fail(
                        "low_energy_zone.sectors", f"sector {self.label(bad[0])} is {what}"
                    )
            return lz
        ring = self.integer(table.get("ring", 1), "low_energy_zone.ring", minimum=0)
        # Within ``ring`` moves (chessboard or taxicab, obstacles ignored) of a DZ sector.
        near = within(dz_mask.reshape(self.height, -1), ring, eight=neighbourhood == 8).ravel()
        return np.flatnonzero(near & ~obstacle_mask & ~dz_mask)

    def team(self, team: str, obstacle_mask: np.ndarray, dz_mask: np.ndarray) -> TeamSetup:
        table = self.table(self.data[team], team)
        self.check_keys(table, _TEAM_KEYS[team], team)
        self.require(table, ["count"], team)
        count = self.integer(table["count"], f"{team}.count", minimum=1)
        given = [k for k in ("start", "spawn") if k in table]
        paths = None
        if "paths" in table:
            paths = self.paths(table["paths"], count)
        if len(given) == 2:
            raise self.fail(team, "give either 'start' or 'spawn', not both")
        if not given and paths is None:
            raise self.fail(team, "needs 'start' (explicit sectors) or 'spawn' (a region)")
        if paths is not None and "spawn" in table:
            raise self.fail(f"{team}.spawn", "scripted paths fix the start; drop 'spawn'")
        closed = obstacle_mask | dz_mask
        if "spawn" in table:
            region = self.sector_set(table["spawn"], f"{team}.spawn")
            region = region[~closed[region]]
            if count > len(region):
                raise self.fail(
                    f"{team}.spawn",
                    f"more units ({count}) than start sectors ({len(region)}) in the region, "
                    "obstacles and the defense zone excluded",
                )
            return TeamSetup(count=count, spawn=tuple(int(s) for s in region))
        if "start" in table:
            start = self.sector_list(table["start"], f"{team}.start")
            key = f"{team}.start"
        else:
            assert paths is not None
            start = [p[0] for p in paths]
            key = f"{team}.paths"
        self.check_starts(key, start, count, obstacle_mask, dz_mask)
        if paths is not None:
            for i, (s, p) in enumerate(zip(start, paths, strict=True)):
                if p[0] != s:
                    raise self.fail(
                        f"{team}.paths[{i}][0]",
                        f"path starts at {self.label(p[0])} but the unit starts at {self.label(s)}",
                    )
        return TeamSetup(
            count=count,
            start=tuple(start),
            paths=None if paths is None else tuple(tuple(p) for p in paths),
        )

    def check_starts(self, key: str, start: list[int], count: int, obstacle_mask: np.ndarray,
                     dz_mask: np.ndarray) -> None:
        """One start sector per unit, each its own, none an obstacle or in the DZ."""
        if count > len(start):
            raise self.fail(key, f"more units ({count}) than start sectors ({len(start)})")
        if count < len(start):
            raise self.fail(key, f"{len(start)} start sectors for {count} units")
        seen: dict[int, int] = {}
        for i, s in enumerate(start):
            if s in seen:
                raise self.fail(
                    f"{key}[{i}]", f"sector {self.label(s)} is also the start of unit {seen[s]}"
                )
            seen[s] = i
            if obstacle_mask[s]:
                raise self.fail(f"{key}[{i}]", f"start sector {self.label(s)} is an obstacle")
            if dz_mask[s]:
                raise self.fail(
                    f"{key}[{i}]", f"start sector {self.label(s)} is inside the defense zone"
                )

    def paths(self, value: Any, count: int) -> list[list[int]]:
        key = "attackers.paths"
        if not isinstance(value, list):
            raise self.fail(key, f"must be a list of paths, not {kind_of(value)}")
        if len(value) != count:
            raise self.fail(key, f"{len(value)} paths for {count} attackers")
        paths = [self.sector_list(p, f"{key}[{i}]") for i, p in enumerate(value)]
        for i, p in enumerate(paths):
            if not p:
                raise self.fail(f"{key}[{i}]", "a path needs at least its start sector")
        return paths

    def check_overlap(self, defenders: TeamSetup, attackers: TeamSetup) -> None:
        d_sectors = defenders.start if defenders.start is not None else defenders.spawn
        a_sectors = attackers.start if attackers.start is not None else attackers.spawn
        assert d_sectors is not None and a_sectors is not None
        common = sorted(set(d_sectors) & set(a_sectors))
        if common:
            d_key = "defenders.start" if defenders.start is not None else "defenders.spawn"
            a_key = "attackers.start" if attackers.start is not None else "attackers.spawn"
            raise self.fail(
                a_key, f"overlaps {d_key} at sector {self.label(common[0])}"
            )

    def check_reachable(self, arena: Arena) -> None:
        setup = arena.attackers
        sectors = setup.start if setup.start is not None else setup.spawn
        key = "attackers.start" if setup.start is not None else "attackers.spawn"
        assert sectors is not None
        dist = arena.dist_to_dz[list(sectors)]
        bad = np.flatnonzero(~np.isfinite(dist))
        if len(bad) == len(sectors):
            raise self.fail("defense_zone", "no attacker can reach the defense zone from its start")
        if len(bad):
            raise self.fail(
                key,
                f"the defense zone cannot be reached from sector {self.label(sectors[bad[0]])}",
            )

    def check_paths(self, arena: Arena) -> None:
        assert arena.attackers.paths is not None
        paths = arena.attackers.paths
        for i, path in enumerate(paths):
            for t, s in enumerate(path):
                where = f"attackers.paths[{i}][{t}]"
                if arena.obstacle_mask[s]:
                    raise self.fail(where, f"sector {self.label(s)} is an obstacle")
                if t and not arena.is_step(np.array(path[t - 1]), np.array(s)):
                    raise self.fail(
                        where,
                        f"sector {self.label(s)} is not a neighbour of {self.label(path[t - 1])}",
                    )
        # Where each attacker stands at each step, holding its last sector, until it enters the DZ.
        horizon = max(len(p) for p in paths)
        entries = [next((k for k, s in enumerate(path) if arena.dz_mask[s]), None)
                   for path in paths]  # once a path: a long path loads in linear time
        for t in range(horizon):
            owner: dict[int, int] = {}
            for i, path in enumerate(paths):
                entered = entries[i]
                if entered is not None and t > entered:
                    continue
                s = path[min(t, len(path) - 1)]
                if s in owner:
                    raise self.fail(
                        f"attackers.paths[{i}]",
                        f"attackers {owner[s]} and {i} would both stand on sector "
                        f"{self.label(s)} at step {t}",
                    )
                owner[s] = i
