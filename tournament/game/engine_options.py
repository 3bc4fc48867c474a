"""Which engine plays a match, and the Cornell engine's options: an engine spec, parsed and
checked (``simple``, ``cornell:latency=1,drop=0.1`` or a table with ``kind``).

The spec is part of what an arena file or a tournament file describes, so it lives with the
game; the engines that play it are in ``tournament.play``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from tournament.checker import Checker
from tournament.errors import SpecError
from tournament.limits import MAX_SUBSTEPS
from tournament.text import did_you_mean
from tournament.variant import coerce, parse_variant


@dataclass(frozen=True)
class CornellOptions:
    """The network and the robots of the Cornell engine (times in planning periods)."""

    latency: float = 0.0
    """Delay of every message, both directions, in planning periods."""
    jitter: float = 0.0
    """Extra random delay, uniform in [0, jitter] periods, per message."""
    drop: float = 0.0
    """Probability that a message is lost."""
    bandwidth: int = 0
    """Order messages a team may send per period (0: unlimited)."""
    speed: float = math.sqrt(2.0)
    """Top speed of a robot, in sector widths per period (sqrt 2: a diagonal per period)."""
    substeps: int = 10
    """Integration steps per planning period."""
    capture_radius: float = 0.3
    """Distance (sector widths) within which a defender intercepts an attacker."""

    def __post_init__(self) -> None:
        problems = []
        if self.latency < 0 or self.jitter < 0:
            problems.append("latency and jitter must be at least 0")
        if not 0.0 <= self.drop < 1.0:
            problems.append(f"drop must be in [0, 1), not {self.drop}")
        if self.bandwidth < 0:
            problems.append(f"bandwidth must be at least 0, not {self.bandwidth}")
        if self.speed <= 0 or self.substeps < 1 or self.capture_radius <= 0:
            problems.append("speed, substeps and capture_radius must be positive")
        if self.substeps > MAX_SUBSTEPS:
            problems.append(f"substeps must be at most {MAX_SUBSTEPS}, not {self.substeps}")
        if problems:
            raise SpecError("cornell engine: " + "; ".join(problems))

    @classmethod
    def from_params(cls, params: dict[str, Any], where: str = "cornell") -> CornellOptions:
        """Options from spec or file parameters, each checked against its type."""
        import typing

        hints = typing.get_type_hints(cls)
        values = {}
        for key, value in params.items():
            if key not in hints:
                raise SpecError(f"{where}: unknown engine parameter {key!r}"
                                f"{did_you_mean(key, list(hints))} (parameters: "
                                f"{', '.join(hints)})")
            values[key] = coerce(value, hints[key], f"{where}:{key}")
        return cls(**values)


ENGINE_OPTIONS: dict[str, Any] = {"simple": None, "cornell": CornellOptions}
"""Each engine's kind, and the dataclass of its options (with ``from_params``; None: the
engine takes none). The engines themselves are ``tournament.play.engines.ENGINES``."""


def engine_from_spec(spec: str | dict[str, Any] | None) -> tuple[str, dict[str, Any]]:
    """(kind, parameters) from ``simple``, ``cornell:latency=1,drop=0.1`` or a table with
    ``kind``; parameters are checked."""
    if spec is None:
        return "simple", {}
    if isinstance(spec, str):
        variant = parse_variant(spec)
        kind, params = variant.name, dict(variant.params)
    elif isinstance(spec, dict):
        params = dict(spec)
        kind = params.pop("kind", "simple")
    else:
        raise SpecError(f"an engine is a spec (cornell:latency=1) or a table with kind, not "
                        f"{spec!r}")
    if not isinstance(kind, str) or kind not in ENGINE_OPTIONS:
        hint = did_you_mean(kind, list(ENGINE_OPTIONS)) if isinstance(kind, str) else ""
        raise SpecError(f"unknown engine {kind!r}{hint} (engines: {', '.join(ENGINE_OPTIONS)})")
    options = ENGINE_OPTIONS[kind]
    if options is None:
        if params:
            raise SpecError(f"the {kind} engine takes no parameters, not {sorted(params)}")
        return kind, {}
    return kind, asdict(options.from_params(params, kind))


def read_engine(check: Checker, value: Any, key: str = "engine") -> tuple[str, dict[str, Any]]:
    """``engine_from_spec`` of a file's ``engine`` entry; a fault is the file's, at ``key``."""
    return check.within(key, lambda: engine_from_spec(value))
