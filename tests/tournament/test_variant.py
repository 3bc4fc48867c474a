"""Strategy specs NAME:key=value,... and parameter checking."""

from __future__ import annotations

import pytest

from tournament.errors import SpecError
from tournament.variant import Variant, format_label, parse_variant


@pytest.mark.parametrize(
    ("spec", "name", "params"),
    [
        ("greedy", "greedy", {}),
        ("greedy:", "greedy", {}),
        ("lp:horizon=6", "lp", {"horizon": 6}),
        ("lp:w_a=0.95,w_lz=0.05", "lp", {"w_a": 0.95, "w_lz": 0.05}),
        ("x:flag=true,name=ends", "x", {"flag": True, "name": "ends"}),
        ('x:p="g-alt:n_dsn=6,y=1"', "x", {"p": "g-alt:n_dsn=6,y=1"}),
        ("x:p=g-alt:n_dsn=6", "x", {"p": "g-alt:n_dsn=6"}),
        ("x:v=[1, 2]", "x", {"v": [1, 2]}),
        (" x : a = 1 ", "x", {"a": 1}),
    ],
)
def test_parse(spec, name, params):
    assert parse_variant(spec) == Variant(name, params)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("", "empty"),
        (":a=1", "name before ':' is missing"),
        ("x:a", "is not key=value"),
        ("x:a=1,a=2", "given twice"),
        ('x:a="open', "unbalanced"),
        ("x:a=", "value is missing"),
        ("x:a-b=1", "not a parameter name"),
    ],
)
def test_parse_errors(spec, message):
    with pytest.raises(SpecError, match=message):
        parse_variant(spec)


def test_labels_round_trip():
    for spec in ("greedy", "x:a=1,b=0.5,c=true,d=ends", 'x:p="g-alt:n_dsn=6"'):
        variant = parse_variant(spec)
        assert parse_variant(variant.label) == variant
    assert format_label("x", {"b": 1, "a": "two words"}) == 'x:a="two words",b=1'


def _quoted(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


@pytest.mark.parametrize("depth", [1, 2, 3, 5])
def test_specs_nested_in_quoted_values_parse_and_round_trip(depth):
    inner = "g-alt"
    for _ in range(depth):  # g-combined of g-combined of ...: each level's quotes escaped
        inner = f"g-combined:first={_quoted(inner)},second=g-velocity"
    variant = parse_variant(f"lp-defense:predictor={_quoted(inner)},horizon=8")
    assert variant.params == {"predictor": inner, "horizon": 8}
    assert parse_variant(variant.label) == variant
    nested = parse_variant(inner)
    assert nested.name == "g-combined" and nested.params["second"] == "g-velocity"


def test_create_checks_names_and_parameters(strategies):
    from tournament.game.team import Team

    assert strategies.create("drone:speed=1").speed == 1.0  # ints are fine for floats
    with pytest.raises(SpecError, match=r"unknown strategy 'gredy' \(did you mean greedy"):
        strategies.create("gredy")
    with pytest.raises(SpecError, match=r"has no parameter 'sped' \(did you mean speed\?\) "
                                        r"\(parameters: speed\)"):
        strategies.create("drone:sped=1")
    with pytest.raises(SpecError, match="drone:speed: must be a number"):
        strategies.create("drone:speed=fast")
    with pytest.raises(SpecError,
                       match='must be one of "auto", "arena", "generated", not "elsewhere"'):
        strategies.create("scripted:source=elsewhere")
    with pytest.raises(SpecError, match=r"speed must be in \(0, 1.5\]"):
        strategies.create("drone:speed=3")
    with pytest.raises(SpecError, match="plays attacker, not defender"):
        strategies.create("drone", Team.DEFENDER)
    assert strategies.create("drone:speed=0.5").label == "drone:speed=0.5"
    assert strategies.create("drone:speed=1.0").label == "drone"


def test_a_value_is_shown_as_a_spec_writes_it_and_an_unannotated_parameter_is_named():
    import inspect

    from tournament.variant import coerce

    with pytest.raises(SpecError, match=r"^s:k: must be a number, not true$"):
        coerce(True, float, "s:k")
    with pytest.raises(SpecError, match=r'^s:k: must be an integer, not "a\\"b"$'):
        coerce('a"b', int, "s:k")
    with pytest.raises(SpecError, match=r"^s:k: this parameter has no type "
                                        r"annotation, so no value can be checked"):
        coerce(5, inspect.Parameter.empty, "s:k")
