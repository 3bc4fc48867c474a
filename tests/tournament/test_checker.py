"""The one checker of TOML files: its readers, and the same fault worded alike in an arena
file and a tournament file."""

from __future__ import annotations

import pytest

from tests.conftest import make_arena
from tournament.checker import Checker, kind_of
from tournament.errors import ArenaError, SpecError
from tournament.runs.config import config_from_dict


def fault(read) -> str:
    with pytest.raises(SpecError) as info:
        read()
    return str(info.value)


@pytest.mark.parametrize(("read", "message"), [
    (lambda c: c.integer("3", "n"), "f.toml: n: must be an integer, not the string '3'"),
    (lambda c: c.integer(True, "n"), "f.toml: n: must be an integer, not the boolean true"),
    (lambda c: c.integer(0, "n", minimum=1), "f.toml: n: must be at least 1, not 0"),
    (lambda c: c.integer(9, "n", maximum=8), "f.toml: n: must be at most 8, not 9"),
    (lambda c: c.integer(9, "n", minimum=1, maximum=8, unit="MiB"),
     "f.toml: n: must be from 1 to 8 MiB, not 9"),
    (lambda c: c.seconds(float("nan"), "t", maximum=60),
     "f.toml: t: must be a number of seconds above 0 and at most 60, not nan"),
    (lambda c: c.seconds("1", "t", maximum=60),
     "f.toml: t: must be a number of seconds above 0 and at most 60, not the string '1'"),
    (lambda c: c.number(0.5, "x", above=0.5, below=1),
     "f.toml: x: must be a number above 0.5 and below 1, not 0.5"),
    (lambda c: c.number(float("inf"), "x", minimum=0),
     "f.toml: x: must be a number at least 0, not inf"),
    (lambda c: c.number([1], "x", maximum=2), "f.toml: x: must be a number at most 2, not a list"),
    (lambda c: c.number(None, "x"), "f.toml: x: must be a number, not None"),
    (lambda c: c.string(1.5, "s"), "f.toml: s: must be a string, not the number 1.5"),
    (lambda c: c.string(" ", "s", blank=False), "f.toml: s: must not be empty"),
    (lambda c: c.boolean("yes", "b"), "f.toml: b: must be true or false, not the string 'yes'"),
    (lambda c: c.choice("x", "c", ("a", "b")), "f.toml: c: must be one of a, b, not 'x'"),
    (lambda c: c.table([], "t"), "f.toml: t: must be a table, not a list"),
    (lambda c: c.check_keys({"a": 1, "z": 2}, ("a", "b"), "t"),
     "f.toml: t.z: unknown key (expected one of: a, b)"),
    (lambda c: c.check_keys({"defender": ["stay"]}, ("attackers", "defenders")),
     "f.toml: defender: unknown key (did you mean defenders?) (expected one of: attackers, "
     "defenders)"),
    (lambda c: c.require({"a": 1}, ("a", "b"), "t"), "f.toml: t.b: is missing"),
    (lambda c: c.within("k", lambda: (_ for _ in ()).throw(SpecError("bad spec"))),
     "f.toml: k: bad spec"),
])
def test_each_reader_names_the_file_the_key_and_the_fault(read, message):
    assert fault(lambda: read(Checker("f.toml"))) == message


def test_readers_return_what_they_accept():
    check = Checker("f.toml")
    assert check.integer(5, "n", minimum=1, maximum=8) == 5
    assert check.number(0, "x", minimum=0, below=1) == 0.0
    assert check.seconds(2, "t", maximum=60) == 2.0 and check.boolean(False, "b") is False
    assert check.choice("b", "c", ("a", "b")) == "b" and check.string(" x", "s") == " x"
    assert kind_of(None) == "NoneType" and kind_of({}) == "a table"


def test_the_error_is_the_files_own():
    with pytest.raises(ArenaError) as info:
        Checker("a.toml", ArenaError).table(1, "rules")
    assert (info.value.source, info.value.key) == ("a.toml", "rules")
    assert str(info.value) == "a.toml: rules: must be a table, not the integer 1"


@pytest.mark.parametrize(("key", "value"), [
    ("rules", {"swap": True}),
    ("rules", {"swap_intercepts": "yes"}),
    ("rules", {"capture": "near"}),
    ("rules", ["capture"]),
    ("name", ""),
    ("name", 7),
    ("description", 7),
    ("colour", "red"),
])
def test_an_arena_file_and_a_tournament_file_word_one_fault_alike(key, value):
    with pytest.raises(ArenaError) as arena:
        make_arena(**{key: value})
    with pytest.raises(SpecError) as tournament:
        config_from_dict({key: value}, source="test.toml", default_name="t")
    arena_text, tournament_text = str(arena.value), str(tournament.value)
    if key == "colour":  # the two files allow different keys, and say which
        arena_text, tournament_text = (t.split(" (expected")[0]
                                       for t in (arena_text, tournament_text))
    assert arena_text == tournament_text
    assert arena_text.startswith(f"test.toml: {key}")


def test_an_engine_fault_reads_alike():
    with pytest.raises(ArenaError) as arena:
        make_arena(engine={"kind": "cornell", "latency": -1})
    with pytest.raises(SpecError) as tournament:
        config_from_dict({"engine": {"kind": "cornell", "latency": -1}}, source="test.toml",
                         default_name="t")
    assert str(arena.value) == str(tournament.value)
    assert "test.toml: engine: cornell engine: latency and jitter" in str(arena.value)
