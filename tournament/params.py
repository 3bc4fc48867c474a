"""Keyword parameters of configurable plugins (strategies, predictors): types, defaults, docs."""

from __future__ import annotations

import inspect
import re
import typing
import weakref
from dataclasses import dataclass
from typing import Any, ClassVar

from tournament.variant import format_label


@dataclass(frozen=True)
class Parameter:
    """One keyword parameter of a strategy or predictor: a tournament can vary it."""

    name: str
    annotation: Any
    default: Any
    doc: str = ""

    @property
    def type_name(self) -> str:
        """The parameter's type as text, e.g. ``int`` or ``'all' | 'ends'``."""
        ann = self.annotation
        if ann is inspect.Parameter.empty:
            return "(no type annotation)"
        if typing.get_origin(ann) is typing.Literal:
            return " | ".join(repr(a) for a in typing.get_args(ann))
        if isinstance(ann, type):
            return ann.__name__
        return str(ann).replace("typing.", "")

    def to_dict(self) -> dict[str, Any]:
        """The parameter as a JSON-ready dict."""
        return {"name": self.name, "type": self.type_name, "default": self.default,
                "doc": self.doc}


class Configurable:
    """A plugin class whose keyword ``__init__`` parameters make its variants.

    Each parameter has a type annotation and a default; a ``Parameters:`` section of the class
    docstring (``name: text`` lines) documents them. The values an instance was made with are
    kept in ``params``.
    """

    name: ClassVar[str] = ""
    params: dict[str, Any]

    def __new__(cls, *args: Any, **kwargs: Any) -> Any:
        """Record the keyword arguments the instance was made with."""
        self = super().__new__(cls)
        if args:
            raise TypeError(f"{cls.__name__} takes keyword parameters only")
        signature, parameters = _read(cls)
        names = {p.name for p in parameters}
        if names.issuperset(kwargs) and _keywords_only(cls, signature):
            # what binding gives (every parameter, in order, its default where not given),
            # without binding: a strategy is made for every match
            self.params = {p.name: kwargs.get(p.name, p.default) for p in parameters}
            return self
        bound = signature.bind(self, **kwargs)
        bound.apply_defaults()
        self.params = {k: v for k, v in bound.arguments.items() if k in names}
        return self

    @classmethod
    def summary(cls) -> str:
        """The first line of the class docstring."""
        return summary_of(cls)

    @classmethod
    def parameters(cls) -> list[Parameter]:
        """The keyword parameters, with types, defaults and docs."""
        return parameters_of(cls)

    @property
    def label(self) -> str:
        """The variant's name as written on a command line: ``name`` or ``name:k=v,...``."""
        defaults = {p.name: p.default for p in self.parameters()}
        changed = {k: v for k, v in self.params.items() if defaults.get(k, object()) != v}
        return format_label(self.name, changed)


_KEYWORDS: weakref.WeakKeyDictionary[type, tuple[Any, bool]] = weakref.WeakKeyDictionary()
"""``_keywords_only`` of each class, with the ``__init__`` it was read from."""


def _keywords_only(cls: type[Configurable], signature: inspect.Signature) -> bool:
    """Whether ``self`` comes first in ``cls.__init__`` and every parameter after it is one a
    keyword binds (none positional-only), with a default."""
    known = _KEYWORDS.get(cls)
    if known is not None and known[0] is cls.__init__:
        return known[1]
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    first, *rest = [*signature.parameters.values(), None]
    plain = first is not None and first.name == "self" and all(
        p is None or (p.kind in kinds and p.default is not p.empty)
        or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) for p in rest)
    _KEYWORDS[cls] = (cls.__init__, plain)
    return plain


def parameters_of(cls: type[Configurable]) -> list[Parameter]:
    """``cls``'s parameters as the tool reads them (its ``__init__`` and docstring), never by
    a ``parameters`` a plugin's class overrides: the host calls no plugin method to learn
    them."""
    return list(_read(cls)[1])


def summary_of(cls: type[Configurable]) -> str:
    """``cls``'s description line (the first of its own docstring, not one it inherits) as
    the tool reads it, never by a ``summary`` a plugin's class overrides."""
    own = vars(cls).get("__doc__")
    doc = inspect.cleandoc(own) if isinstance(own, str) else ""
    return doc.strip().splitlines()[0].replace("``", "") if doc.strip() else ""


_READ: weakref.WeakKeyDictionary[type, tuple[Any, inspect.Signature, tuple[Parameter, ...]]] = (
    weakref.WeakKeyDictionary())
"""Per class: its ``__init__``, that one's signature and the parameters read from it. Reading
them costs about a millisecond a class (signature, type hints, docstring), and every strategy
a match makes needs them; a class given another ``__init__`` is read again."""


def _read(cls: type[Configurable]) -> tuple[inspect.Signature, tuple[Parameter, ...]]:
    """The signature of ``cls.__init__`` and the parameters read from it and the docstring."""
    known = _READ.get(cls)
    if known is not None and known[0] is cls.__init__:
        return known[1], known[2]
    sig = inspect.signature(cls.__init__)
    try:
        hints = typing.get_type_hints(cls.__init__)
    except Exception:  # an unresolvable annotation: fall back to the raw text
        hints = {}
    docs = _param_docs(inspect.getdoc(cls) or "")
    params = []
    for p in sig.parameters.values():
        if p.name == "self" or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        if p.default is inspect.Parameter.empty:
            raise TypeError(f"{cls.__name__}: parameter {p.name!r} needs a default")
        if not _plain(p.default):  # compared and written by the tool: no code of its own
            raise TypeError(f"{cls.__name__}: parameter {p.name!r} has a default of type "
                            f"{type(p.default).__name__} that is no plain data (or too large):"
                            " give a number, text, true/false, None, or a list of them, as a"
                            " TOML file can write them")
        params.append(
            Parameter(p.name, hints.get(p.name, p.annotation), p.default, docs.get(p.name, ""))
        )
    _READ[cls] = (cls.__init__, sig, tuple(params))
    return sig, tuple(params)


def _plain(value: Any, depth: int = 0) -> bool:
    """Whether ``value`` is plain data, as a TOML file can write it: None, a bool, a float,
    an int of 64 bits, a str of at most 4,096 characters (exactly those types), or a tuple
    or list of at most 256 of them (nested at most 4 deep)."""
    kind = type(value)
    if value is None or kind in (bool, float):
        return True
    if kind is int:
        return -(1 << 63) <= value < (1 << 63)
    if kind is str:
        return len(value) <= 4096
    return kind in (tuple, list) and depth < 4 and len(value) <= 256 and all(
        _plain(v, depth + 1) for v in value)


def _param_docs(doc: str) -> dict[str, str]:
    """Parse ``name: text`` lines of a ``Parameters:`` docstring section."""
    docs: dict[str, str] = {}
    lines = doc.splitlines()
    if "Parameters:" not in (line.strip() for line in lines):
        return docs
    start = [line.strip() for line in lines].index("Parameters:") + 1
    indent = None
    current = None
    for line in lines[start:]:
        if not line.strip() or not line[0].isspace():
            break
        depth = len(line) - len(line.lstrip())
        indent = depth if indent is None else indent
        match = re.match(r"(\w+):\s*(.*)", line.strip())
        if depth == indent and match:
            current = match.group(1)
            docs[current] = match.group(2)
        elif current:
            docs[current] = f"{docs[current]} {line.strip()}"
    return docs
