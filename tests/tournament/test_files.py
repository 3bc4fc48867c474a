"""Every file the tool reads gets a clear error or is accepted: never a traceback, a hang or
unbounded memory. Property-based: arbitrary bytes and arbitrary TOML/JSON values to each
loader."""

from __future__ import annotations

import copy
import json
import os
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tournament.errors import TournamentError
from tournament.files import MAX_DEPTH, MAX_FILE_BYTES, output_file, output_folder, read_text
from tournament.game.arena_file import arena_from_dict, arena_from_text, load_arena_file
from tournament.game.record import load_record, record_from_data
from tournament.play.plan import load_state, state_from_data
from tournament.runs.config import config_from_dict, load_config
from tournament.runs.store import Store

SMALL = {
    "width": 9, "height": 9, "max_steps": 30,
    "defense_zone": {"sectors": [[4, 4]]}, "low_energy_zone": {"ring": 1},
    "defenders": {"count": 2, "start": [[3, 4], [5, 4]]},
    "attackers": {"count": 2, "spawn": [{"border": 1}]},
}
TOURNAMENT = {"seeds": 2, "arenas": ["small"], "defenders": ["stay"], "attackers": ["drone"]}

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
)
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=5)),
    max_leaves=30)
toml_scalars = st.one_of(
    st.booleans(), st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
)
toml_values = st.recursive(toml_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=5)),
    max_leaves=30)

PROPERTY = settings(max_examples=150, deadline=2000,
                    suppress_health_check=[HealthCheck.too_slow])


def clear_or_accepted(load, *args) -> None:
    """The loader returns, or raises the tool's own error; quickly."""
    t0 = time.perf_counter()
    try:
        load(*args)
    except TournamentError as exc:
        assert str(exc)
    assert time.perf_counter() - t0 < 2.0


def mutate(base: dict, path: list, value) -> dict:
    """``base`` with the value at ``path`` (keys and indices) replaced."""
    data = copy.deepcopy(base)
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


ARENA_PATHS = [["width"], ["height"], ["max_steps"], ["neighbourhood"], ["obstacles"],
               ["defense_zone"], ["defense_zone", "sectors"], ["defense_zone", "centre"],
               ["low_energy_zone"], ["low_energy_zone", "ring"], ["defenders"],
               ["defenders", "count"], ["defenders", "start"], ["defenders", "start", 0],
               ["attackers", "spawn"], ["attackers", "paths"], ["attackers", "count"],
               ["rules"], ["engine"], ["description"], ["name"], ["junk"]]
TOURNAMENT_PATHS = [["seeds"], ["seed"], ["arenas"], ["defenders"], ["attackers"],
                    ["time_limit"], ["max_steps"], ["rules"], ["engine"], ["isolation"],
                    ["memory_limit"], ["name"], ["description"], ["junk"]]


@PROPERTY
@given(st.one_of(st.binary(max_size=2000),
                 st.binary(min_size=100, max_size=4000).map(lambda b: b"SQLite format 3\x00" + b)))
def test_arbitrary_bytes_to_every_loader(tmp_path_factory, thesis_arena, data):
    folder = tmp_path_factory.mktemp("bytes")
    path = folder / "f"
    path.write_bytes(data)
    for load in (load_arena_file, load_config, load_record):
        clear_or_accepted(load, path)
    clear_or_accepted(load_state, path, thesis_arena)
    for readonly in (True, False):  # as a results database
        clear_or_accepted(lambda ro=readonly: Store(path, readonly=ro).close())


@PROPERTY
@given(st.sampled_from(ARENA_PATHS), toml_values)
def test_arbitrary_values_in_an_arena(path, value):
    data = mutate(SMALL, path, value)
    clear_or_accepted(lambda: arena_from_dict(data, source="a.toml", default_name="a"))


@PROPERTY
@given(st.sampled_from(TOURNAMENT_PATHS), toml_values)
def test_arbitrary_values_in_a_tournament(path, value):
    data = mutate(TOURNAMENT, path, value)
    clear_or_accepted(lambda: config_from_dict(data, source="t.toml", default_name="t"))


@PROPERTY
@given(values)
def test_arbitrary_json_as_a_state(thesis_arena, value):
    clear_or_accepted(state_from_data, value, thesis_arena, "s.json")
    if isinstance(value, dict):
        clear_or_accepted(state_from_data, {"defenders": [110], "attackers": [0], **value},
                          thesis_arena, "s.json")


@PROPERTY
@given(st.sampled_from(["format", "width", "steps", "defender_positions",
                        "attacker_positions", "events", "planning_time", "figures", "seed",
                        "time_limit", "oracle", "rules"]), values)
def test_arbitrary_json_in_a_record(record_data, key, value):
    clear_or_accepted(record_from_data, {**record_data, key: value}, "r.json")


@pytest.fixture(scope="module")
def thesis_arena():
    from tournament.plugins.manager import arena_registry

    return arena_registry().get("thesis-300")


@pytest.fixture(scope="module")
def record_data(thesis_arena):
    from tournament.play.simple import play_match
    from tournament.plugins.manager import strategy_registry

    strategies = strategy_registry()
    record = play_match(thesis_arena, strategies.create("greedy"), strategies.create("drone"), 1)
    return json.loads(record.to_json())


def test_a_real_record_round_trips(record_data):
    assert record_from_data(record_data, "r.json").to_dict() == record_data


@pytest.mark.parametrize("text", [
    "a = " + "[" * 100_000 + "]" * 100_000,
    "a = " + "[" * (MAX_DEPTH + 2) + "]" * (MAX_DEPTH + 2),
    "x = " + "{ y = " * 2000 + "1" + " }" * 2000,
])
def test_deep_nesting_is_refused(tmp_path, text):
    with pytest.raises(TournamentError, match="nested more than"):
        arena_from_text(text, source="a.toml", default_name="a")
    path = tmp_path / "t.toml"
    path.write_text(text)
    with pytest.raises(TournamentError, match="nested more than"):
        load_config(path)
    state = tmp_path / "s.json"
    state.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(TournamentError, match="nested more than"):
        load_record(state)


def test_only_regular_files_are_read(tmp_path):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    zero = tmp_path / "zero.toml"
    zero.symlink_to("/dev/zero")
    t0 = time.perf_counter()
    for path in (fifo, zero):
        with pytest.raises(TournamentError, match="not a regular file"):
            load_arena_file(path)
    assert time.perf_counter() - t0 < 1.0
    with pytest.raises(TournamentError, match="is a directory"):
        read_text(tmp_path, "arena")
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)
    with pytest.raises(TournamentError, match="at most"):
        load_config(big)
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b"name = \"caf\xe9\"\n")
    with pytest.raises(TournamentError, match="not UTF-8"):
        load_config(latin)


def test_a_huge_defense_zone_loads_in_memory_linear_in_the_sectors():
    """500 x 500 sectors with a 246,016-sector DZ: distances from the DZ by one BFS, the LZ
    ring by a distance transform (neither sectors x DZ)."""
    import resource

    data = {"width": 500, "height": 500, "max_steps": 10,
            "defense_zone": {"sectors": [{"rows": [2, 497], "cols": [2, 497]}]},
            "defenders": {"count": 1, "start": [[0, 0]]},
            "attackers": {"count": 1, "start": [[499, 499]]}}
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    arena = arena_from_dict(data, source="big.toml", default_name="big")
    assert len(arena.defense_zone) == 496 * 496
    assert arena.dist_to_dz.max() == 2 and len(arena.low_energy_zone) == 4 * 498 - 4
    grown_mib = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    assert grown_mib < 1024


def test_an_output_file_is_checked_before_anything_is_written(tmp_path):
    db = tmp_path / "results.sqlite"
    Store(db).close()
    kept = db.read_bytes()
    with pytest.raises(TournamentError, match="holds a SQLite database"):
        output_file(db, "--out")
    with pytest.raises(TournamentError, match=r"--gif .*movie\.png: must end in \.gif"):
        output_file(tmp_path / "movie.png", "--gif", (".gif",))
    with pytest.raises(TournamentError, match=r"must end in \.png, \.svg or \.pdf"):
        output_file(tmp_path / "map.jpg", "--out", (".png", ".svg", ".pdf"))
    with pytest.raises(TournamentError, match="is a folder"):
        output_file(tmp_path, "--out")
    with pytest.raises(TournamentError, match="is not a regular file"):
        output_file("/dev/null", "--out")
    assert db.read_bytes() == kept
    old = tmp_path / "old.csv"
    old.write_text("id\n")  # an earlier export is overwritten, as asked
    assert output_file(old, "--out") == old
    assert output_file(tmp_path / "new.GIF", "--gif", (".gif",)).name == "new.GIF"


def test_an_output_folder_must_not_be_a_file(tmp_path):
    (tmp_path / "report").write_text("x")
    with pytest.raises(TournamentError, match=r"--out .*report: is a file, not a folder"):
        output_folder(tmp_path / "report", "--out")
    assert output_folder(tmp_path / "new", "--out") == tmp_path / "new"
