from __future__ import annotations

from typing import Any, Literal

import pytest

from tournament.params import Configurable


class Knobs(Configurable):
    """A test configurable.

    Parameters:
        size: how many.
        mode: which way.
    """

    name = "knobs"

    def __init__(self, size: int = 3, mode: Literal["a", "b"] = "a") -> None:
        self.size, self.mode = size, mode


def test_parameters_are_read_once_and_a_caller_cannot_change_them():
    first = Knobs.parameters()
    assert [(p.name, p.default, p.doc) for p in first] == [("size", 3, "how many."),
                                                            ("mode", "a", "which way.")]
    first.clear()
    again = Knobs.parameters()
    assert [p.name for p in again] == ["size", "mode"]
    assert again[0] is Knobs.parameters()[0]  # kept, not read anew


def test_a_class_given_another_init_is_read_again(monkeypatch):
    class Local(Knobs):
        pass

    assert [p.name for p in Local.parameters()] == ["size", "mode"]

    def other(self, depth: float = 0.5) -> None:
        self.depth = depth

    monkeypatch.setattr(Local, "__init__", other)
    assert [(p.name, p.default) for p in Local.parameters()] == [("depth", 0.5)]
    assert Local(depth=2.0).params == {"depth": 2.0}
    assert Knobs(size=4).params == {"size": 4, "mode": "a"}


def test_params_and_label_follow_the_values_given():
    knobs = Knobs(mode="b")
    assert knobs.params == {"size": 3, "mode": "b"}
    assert knobs.label == "knobs:mode=b"
    assert Knobs().label == "knobs"
    with pytest.raises(TypeError, match="keyword parameters only"):
        Knobs(4)


def test_params_read_as_binding_reads_them_keyword_or_not():
    class Mixed(Configurable):
        def __init__(self, x: int = 1, y: str = "a", *, z: float = 2.0) -> None:
            pass

    class Positional(Configurable):
        def __init__(self, x: int = 1, /, y: int = 2) -> None:
            pass

    class Open(Configurable):
        def __init__(self, x: int = 1, **extra: Any) -> None:
            pass

    assert Mixed().params == {"x": 1, "y": "a", "z": 2.0}
    assert list(Mixed(z=3.0, x=5).params.items()) == [("x", 5), ("y", "a"), ("z", 3.0)]
    assert Positional(y=3).params == {"x": 1, "y": 3}
    assert Open(x=2, other=3).params == {"x": 2}
    for make in (lambda: Mixed(q=1), lambda: Positional(x=3), lambda: Mixed(self=1)):
        with pytest.raises(TypeError):
            make()


def test_a_class_without_a_docstring_of_its_own_has_no_description():
    from tournament import Strategy
    from tournament.params import summary_of

    class Described(Strategy):
        """Stays where it is.

        More text."""

    class Undescribed(Described):
        pass

    assert summary_of(Described) == "Stays where it is."
    assert summary_of(Undescribed) == ""  # not "Stays where it is.", nor the base class's


class _Loud(float):
    """A float of its own: its comparisons are its code, not plain data's."""


@pytest.mark.parametrize("default", [
    __import__("numpy").zeros(2), _Loud(1.0), {"a": 1}, object(), [1, [2, {"x": 3}]],
    10 ** 5000, "x" * 5000, [0] * 300], ids=["array", "float-subclass", "table", "object",
                                             "nested-table", "huge-int", "long-text",
                                             "long-list"])
def test_a_default_that_is_no_plain_data_is_refused(default):
    # The tool compares given values with defaults to name a variant: a default whose
    # comparison is code (a numpy array's answer cannot be told true or false) is refused.
    class Odd(Configurable):
        """Takes an odd default."""

        name = "odd"

        def __init__(self, w: Any = default) -> None:
            self.w = w

    with pytest.raises(TypeError, match="parameter 'w' has a default of type"):
        Odd.parameters()


def test_plain_defaults_and_lists_of_them_are_taken():
    class Plain(Configurable):
        """Takes plain defaults."""

        name = "plain"

        def __init__(self, a: Any = None, b: Any = (1, 2.5, "x", True), c: Any = [[0]]) -> None:  # noqa: B006
            self.a, self.b, self.c = a, b, c

    assert [p.default for p in Plain.parameters()] == [None, (1, 2.5, "x", True), [[0]]]


def test_a_parameter_without_a_type_says_so_in_its_listing():
    class Untyped(Configurable):
        """Takes an untyped parameter."""

        name = "untyped"

        def __init__(self, depth=0.5) -> None:
            self.depth = depth

    (param,) = Untyped.parameters()
    assert param.type_name == "(no type annotation)"
    assert param.to_dict()["type"] == "(no type annotation)"
