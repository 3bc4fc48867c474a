"""Seats: how an engine calls one team's strategy, in its own process or in a process of its own.

A strategy is untrusted code. Whatever it does while it plays (its constructor, ``start``,
``step``, ``script``) loses at most its own match: an exception of any kind (``SystemExit``
and ``KeyboardInterrupt`` included), an answer that is not a list of sector ids, running past
the time limit, ending or killing its process, exhausting memory. Each becomes a
``StrategyFailed`` that names the team.

``LocalSeat`` runs the strategy in the engine's process: the time limit is SIGALRM (it cannot
interrupt C code or a strategy that blocks the signal; a worker's heartbeat lets the
tournament's watchdog kill the worker then). ``ProcessSeat`` runs it in a forked child that
owns nothing of the engine: it gets a copy of each observation as bytes and returns only its
decision as JSON, the parent kills it at the time limit, and it runs under a memory limit.
"""

from __future__ import annotations

import _signal  # type: ignore[import-not-found]  # C-level signal calls, no stub
import json
import math
import os
import select
import signal
import socket
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from tournament.choices import DEFAULT_MEMORY_LIMIT, ISOLATIONS, MATCH_BUDGET
from tournament.errors import TournamentError
from tournament.game.arena import Arena, arena_from_fields
from tournament.game.record import Figures
from tournament.game.team import Team
from tournament.limits import MAX_HORIZON
from tournament.play.cgroups import freeze, read_usage
from tournament.play.frames import Frames
from tournament.play.sandbox import SandboxError, expose_module, protections, shared_template
from tournament.play.strategy import Decision, Observation, Strategy, observe
from tournament.sealed import readonly
from tournament.text import MAX_TEXT, clean

MAX_FIGURES = 8 << 10
"""Largest JSON size (bytes) of the figures a strategy reports for one step."""
MAX_MATCH_FIGURES = 512 << 10
"""Largest JSON size (bytes) of the figures a strategy reports over one match."""
MAX_FIGURE_TEXT = 200
"""Characters kept of a figure's key or text value."""


SPIN = 150e-6
"""Seconds the parent polls without blocking for an isolated strategy's answer."""

MAX_MESSAGE = 1 << 20
"""Largest message (bytes) the parent accepts from an isolated strategy's process."""

BUILTIN_PLUGIN = "tournament.strategies.plugin"


class StrategyFailed(Exception):
    """A team's strategy broke the rules of play: the match ends, the team at fault."""

    def __init__(self, team: Team, status: str, message: str) -> None:
        self.team = team
        self.status = status
        super().__init__(message)


class StepTimeout(BaseException):
    """Raised inside a strategy that ran past its time limit (a BaseException, so a strategy's
    ``except Exception`` cannot swallow it)."""


@dataclass(frozen=True)
class Recipe:
    """How to make a strategy where it will play (under isolation: in its own process)."""

    label: str
    make: Callable[[], Strategy]
    oracle: bool = False
    """Whether the tournament entry grants it the enemy's script (``oracle = true``)."""
    builtin: bool = False
    """Shipped with the tool (trusted: ``auto`` isolation plays it in the engine's process)."""
    spec: str | None = None
    """The spec a registry makes it from (how the sandbox's template makes it anew); None
    for a strategy object handed over already, which can only play in the engine's process."""
    source: tuple[str, str] | None = None
    """(module, class name) of a strategy class made without arguments, for one that no
    registry holds: how the sandbox's template imports it."""

    @classmethod
    def of(cls, strategy: Strategy, *, oracle: bool = False) -> Recipe:
        """A recipe for a strategy made already (in-process use, and forked children)."""
        return cls(strategy.label, lambda: strategy, oracle=oracle, builtin=True)

    def isolated(self, isolation: str) -> bool:
        """Whether this strategy plays in a process of its own under ``isolation``."""
        if self.spec is None and self.source is None:
            return False
        return isolation in ("process", "sandbox") or (isolation == "auto" and not self.builtin)


# -- signals: the time limit, a user's Ctrl-C, the worker's heartbeat ----------------------------

_state = {"interrupted": False, "signal": int(signal.SIGINT)}
_heartbeat: list[Any] = [None]


_in_call = [False]
"""Whether a strategy's call is running under a ``Clock``: a SIGALRM outside one (a call's
timer left running between the calls of a match) is ignored."""


def _alarm(signum: int, frame: Any) -> None:
    if _in_call[0]:
        raise StepTimeout()


def _sigint(signum: int, frame: Any) -> None:
    _state["interrupted"] = True
    _state["signal"] = signum
    raise KeyboardInterrupt


def user_interrupted() -> bool:
    """Whether a real SIGINT (the user's Ctrl-C) or SIGTERM reached this process."""
    return bool(_state["interrupted"])


def stopped_by() -> tuple[str, int]:
    """How the user stopped this process: ("interrupted", 130) for Ctrl-C, ("terminated",
    143) for SIGTERM; the word to print and the exit code (128 + the signal)."""
    signum = _state["signal"]
    return ("terminated" if signum == signal.SIGTERM else "interrupted"), 128 + signum


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM (``kill PID``, a batch scheduler's stop) stops this process
    as Ctrl-C does: the match in flight is given up, every finished one is kept."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def set_heartbeat(beat: Any) -> None:
    """Where a worker process records which team is in a call since when (``beat[0]``: 0 none,
    1 defender, 2 attacker; ``beat[1]``: monotonic start), for the tournament's watchdog."""
    _heartbeat[0] = beat


TEAM_CODES = {Team.DEFENDER: 1, Team.ATTACKER: 2}
_SIGINT, _SIGALRM = int(signal.SIGINT), int(signal.SIGALRM)


class Clock:
    """Per-call time limit in this process: SIGALRM where signals allow (POSIX main thread);
    elsewhere the limit is checked after the call returns."""

    def __init__(self, seconds: float | None, budget: float | None = MATCH_BUDGET) -> None:
        self.seconds = seconds
        self.budget = budget
        """Seconds each strategy may think over the whole match."""
        main = threading.current_thread() is threading.main_thread()
        self.armed = seconds is not None and hasattr(signal, "setitimer") and main
        self.interval = max(seconds or 0.0, 1e-6)  # 0 would disarm the timer
        self.catch_sigint = main and _signal.getsignal(_SIGINT) is signal.default_int_handler
        self.previous: dict[int, Any] = {}
        self.held = False
        """Inside ``with``: a call's timer is left to the next call's, or to the end of the
        block, to stop (a system call fewer a call)."""
        self.outer: list[float] = []
        """Of each call another was made in (a strategy asking for the enemy's script): its
        timer's time left (none of it is spent on the inner call)."""

    def __enter__(self) -> Clock:
        self.held = True
        if self.armed:
            self.previous[_SIGALRM] = _signal.signal(_SIGALRM, _alarm)
        if self.catch_sigint:
            self.previous[_SIGINT] = _signal.signal(_SIGINT, _sigint)
        return self

    def __exit__(self, *exc: object) -> None:
        self.held = False
        if self.armed:
            _in_call[0] = False
            signal.setitimer(signal.ITIMER_REAL, 0)
        for signum, handler in self.previous.items():
            _signal.signal(signum, handler)

    def arm(self) -> None:
        """Start a call's time limit (handlers re-armed: a strategy may have changed them in
        its previous call); ``disarm`` ends it, however the call ended."""
        # The C-level calls: signal.signal's enum conversions cost more than a baseline step.
        if self.catch_sigint and _signal.getsignal(_SIGINT) is not _sigint:
            _signal.signal(_SIGINT, _sigint)
        if self.armed:
            if _signal.getsignal(_SIGALRM) is not _alarm:
                _signal.signal(_SIGALRM, _alarm)
            _signal.pthread_sigmask(_signal.SIG_UNBLOCK, (_SIGALRM,))
            if _in_call[0]:  # inside another call: its timer waits until this one ends
                self.outer.append(signal.getitimer(signal.ITIMER_REAL)[0])
            signal.setitimer(signal.ITIMER_REAL, self.interval)
            _in_call[0] = True  # the flag is the main thread's, as the signal's handler is

    def pause(self) -> float:
        """Stop the running call's timer while the tool serves it (the enemy's script it
        asked for); what was left of it, for ``resume``."""
        if not (self.armed and _in_call[0]):
            return 0.0
        left = signal.getitimer(signal.ITIMER_REAL)[0]
        signal.setitimer(signal.ITIMER_REAL, 0)
        return left

    def resume(self, left: float) -> None:
        """Start again the timer ``pause`` stopped."""
        if left > 0:
            signal.setitimer(signal.ITIMER_REAL, left)

    def disarm(self) -> None:
        """End the time limit ``arm`` started (back in an outer call, resume its own)."""
        if self.armed:
            if self.outer:
                signal.setitimer(signal.ITIMER_REAL, self.outer.pop())  # 0: it was paused
                return
            _in_call[0] = False
            if not self.held:
                signal.setitimer(signal.ITIMER_REAL, 0)


# -- answers --------------------------------------------------------------------------------------


def jsonable(value: Any, depth: int = 0) -> Any:
    """``value`` as plain JSON data: finite numbers (a non-finite float is None), short safe
    strings (``tournament.text.clean``), lists and dicts of them; anything else, and
    anything nested deeper than 8 levels, as a short safe text."""
    if depth > 8:
        return "..."
    kind = type(value)
    if kind is dict:
        out = {}
        for k, v in value.items():  # plain keys and numbers, as most figures are, as they are
            key = k if (type(k) is str and len(k) <= MAX_FIGURE_TEXT and k.isascii()
                        and k.isprintable()) else clean(k, MAX_FIGURE_TEXT)
            vk = type(v)
            out[key] = v if (vk is int or vk is bool or v is None or (
                vk is float and math.isfinite(v)) or (
                vk is str and len(v) <= MAX_FIGURE_TEXT and v.isascii() and v.isprintable())
            ) else jsonable(v, depth + 1)
        return out
    if kind in (list, tuple):
        return [jsonable(v, depth + 1) for v in value]
    if kind is np.ndarray:
        return jsonable(value.tolist(), depth)
    if isinstance(value, np.generic) and kind.__module__ == "numpy":
        return jsonable(value.item(), depth)
    if kind is float:
        return value if math.isfinite(value) else None
    if kind is bool or kind is int or value is None:
        return value
    if kind is str:
        return clean(value, MAX_FIGURE_TEXT)
    return clean(f"<{kind.__name__}>", MAX_FIGURE_TEXT)


_MAKE_ENCODER = getattr(json.encoder, "c_make_encoder", None)
_ENCODE = _MAKE_ENCODER and _MAKE_ENCODER(
    None, json.JSONEncoder().default, json.encoder.encode_basestring_ascii, None, ": ", ", ",
    False, False, True)
"""``json.dumps``'s own C encoder made once (``json.dumps`` makes one a call), without its
check for cycles: what ``jsonable`` returns is built anew and has none."""


def json_text(figures: Any) -> str:
    """``json.dumps(figures)`` for what ``jsonable`` returned."""
    if _ENCODE is None:
        return json.dumps(figures)
    return "".join(_ENCODE(figures, 0))


def sized(team: Team, figures: dict[str, Any]) -> tuple[dict[str, Any], int, bool]:
    """A step's cleaned figures, their JSON size and whether it is exact: a flat dict of
    short plain figures (as most steps report) gets an upper bound, not its text (which
    ``record_json`` then makes with the record's); any other its text (``Figures``). A
    size over ``MAX_FIGURES`` is the strategy's fault."""
    if not figures:
        return figures, 0, True
    bound = _flat_bound(figures)
    if bound is not None and bound <= MAX_FIGURES:
        return figures, bound, False
    text = json_text(figures)
    if len(text) > MAX_FIGURES:
        raise StrategyFailed(team, "strategy_error", f"{team.value} reported figures of "
                             f"{len(text)} bytes for one step (at most {MAX_FIGURES})")
    return Figures(figures, text), len(text), True


_LARGEST_FLAT_INT = 10 ** 15
_FLOAT_TEXT = 24  # the longest repr of a double: "-2.2250738585072014e-308"


def _flat_bound(figures: dict[str, Any]) -> int | None:
    """An upper bound of ``json_text(figures)``'s length when every key is a plain string
    and every value a bool, None, finite float, int under 10**15 or plain string (``"``
    and ``\\`` are the only characters of these that JSON writes as two); else None."""
    size = 2
    for k, v in figures.items():
        if type(k) is not str or not (k.isascii() and k.isprintable()):
            return None
        kind = type(v)
        if kind is float or v is None or kind is bool:
            size += 2 * len(k) + 6 + _FLOAT_TEXT
        elif kind is int and -_LARGEST_FLAT_INT < v < _LARGEST_FLAT_INT:
            size += 2 * len(k) + 6 + 16
        elif kind is str and v.isascii() and v.isprintable():
            size += 2 * len(k) + 2 * len(v) + 8
        else:
            return None
    return size


def read_answer(team: Team, result: Any) -> tuple[np.ndarray, dict[str, Any], int, bool]:
    """A step's result as a plain array of destinations, JSON-ready figures, their JSON
    size and whether it is exact (``sized``). It runs the strategy's objects' code
    (``__array__``, ``__iter__``, ``repr``), so call it under the strategy's time limit."""
    if isinstance(result, Decision):
        dest, figures = result.destinations, jsonable(result.figures) if result.figures else {}
    else:
        dest, figures = result, {}
    if not isinstance(figures, dict):
        figures = {"figures": figures}
    figures, size, exact = sized(team, figures)
    try:
        array = np.array(dest)
    except Exception as exc:  # ragged, or an object numpy cannot read
        raise StrategyFailed(team, "illegal_move", f"{team.value}: orders are not a sequence "
                                                   f"of sector ids: {exc}") from None
    if array.dtype.kind not in "biuf":  # an object array's kind is "O"
        raise StrategyFailed(team, "illegal_move", f"{team.value}: destinations must be "
                                                   f"sector ids: {_show(array.tolist())}")
    return array, figures, size, exact


def read_script(team: Team, plan: Any, horizon: int, units: int) -> np.ndarray | None:
    """A strategy's ``script`` as a read-only (horizon, units) int64 array, or None."""
    if plan is None:
        return None
    try:
        array = np.array(plan, dtype=np.float64)
    except Exception as exc:
        raise StrategyFailed(team, "strategy_error", f"{team.value}: script is not an array "
                                                     f"of sector ids: {exc}") from None
    if array.shape != (horizon, units) or not np.all(np.isfinite(array)) or np.any(
            array != np.round(array)):
        raise StrategyFailed(team, "strategy_error", f"{team.value}: script must be {horizon} x "
                                                     f"{units} sector ids, got {_show(plan)}")
    return readonly(array.astype(np.int64))


def _show(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


_PLUMBING = os.path.dirname(os.path.abspath(__file__)) + os.sep
"""Where the seats' and the engine's own frames are, left out of a strategy's traceback."""
_PLUGINS_DIR = os.path.join(os.path.dirname(_PLUMBING.rstrip(os.sep)), "plugins") + os.sep
"""Where the registry's frames are (a strategy's constructor is called from there)."""


def _where(exc: BaseException) -> str:
    """`` (File "...", line N, in NAME)``: where the strategy's own code raised, or ""."""
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if not f.filename.startswith(_PLUMBING)
              and not f.filename.startswith(_PLUGINS_DIR)]
    if not frames:
        return ""
    last = frames[-1]
    return f' (File "{last.filename}", line {last.lineno}, in {last.name})'


def _describe(team: Team, exc: BaseException, memory_limit: int | None = None) -> str:
    every = traceback.extract_tb(exc.__traceback__)
    frames = [f for f in every if not f.filename.startswith(_PLUMBING)] or every  # its own
    where = "".join(traceback.format_list(frames[-2:])
                    + traceback.format_exception_only(type(exc), exc)).rstrip()
    if isinstance(exc, MemoryError) and memory_limit:
        return (f"{team.value} ran out of memory (limit {memory_limit} MiB): "
                f"{type(exc).__name__}: {exc}\n{where}")
    return f"{team.value} raised {type(exc).__name__}: {exc}\n{where}"


# -- seats ----------------------------------------------------------------------------------------


class Seat:
    """One team's strategy as an engine sees it."""

    team: Team
    label: str
    granted: bool = False
    failure: StrategyFailed | None = None
    """A fault found while serving the other team (its oracle): raised after that call."""
    figure_bytes: int = 0
    """JSON bytes of the figures it reported so far in the match (bounds for ``unmeasured``)."""
    unmeasured: list[tuple[dict[str, Any], int]] | None = None
    """Of those, the ones counted by an upper bound of their size (``sized``)."""

    def start(self, arena: Arena, rng: np.random.Generator,
              oracle: Callable[[int], np.ndarray | None] | None) -> None:
        """Make the strategy and call its ``start``; ``oracle`` (only when granted) gives the
        enemy's next sectors."""
        raise NotImplementedError

    def step(self, obs: Observation) -> tuple[np.ndarray, dict[str, Any], float]:
        """(destinations, figures, the strategy's own time) for one step."""
        raise NotImplementedError

    def script(self, obs: Observation, horizon: int) -> np.ndarray | None:
        """The strategy's script for the next ``horizon`` steps from ``obs``, or None."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the strategy (and its process)."""

    def tally(self, figures: dict[str, Any], size: int | None = None, exact: bool = True
              ) -> dict[str, Any]:
        """``figures`` (of JSON size ``size``, measured here if None; an upper bound of it
        unless ``exact``), counted against the match's bound (``MAX_MATCH_FIGURES``): bounds
        are measured before they could exceed it."""
        if figures:
            size = len(json.dumps(figures)) if size is None else size
            self.figure_bytes += size
            if not exact:
                if self.unmeasured is None:
                    self.unmeasured = []
                self.unmeasured.append((figures, size))
            if self.figure_bytes > MAX_MATCH_FIGURES and self.unmeasured:
                self.figure_bytes += sum(len(json_text(f)) - bound for f, bound in self.unmeasured)
                self.unmeasured.clear()
            if self.figure_bytes > MAX_MATCH_FIGURES:
                self.close()
                raise StrategyFailed(self.team, "strategy_error", f"{self.team.value} reported "
                                     f"figures over {MAX_MATCH_FIGURES} bytes in the match")
        return figures

    def check(self) -> None:
        """Raise a fault recorded while serving the other team."""
        if self.failure is not None:
            raise self.failure

    @contextmanager
    def paused(self) -> Iterator[None]:
        """While the tool serves this seat's call (the enemy's script it asked for): none of
        it is this seat's time."""
        yield


class LocalSeat(Seat):
    """The strategy plays in this process, each call under the clock."""

    def __init__(self, recipe: Recipe, team: Team, clock: Clock) -> None:
        self.recipe, self.team, self.label, self.clock = recipe, team, recipe.label, clock
        self.granted = recipe.oracle
        self.used = self.served = 0.0
        self.strategy: Strategy | None = None

    @contextmanager
    def paused(self) -> Iterator[None]:
        """The running call's timer stopped, and the time not counted as its (nor by the
        watchdog: its heartbeat shows no call of this seat's meanwhile)."""
        beat = _heartbeat[0]
        code, since = (int(beat[0]), beat[1]) if beat is not None else (0, 0.0)
        if code:
            beat[0] = 0
        left, t0 = self.clock.pause(), time.perf_counter()
        try:
            yield
        finally:
            spent = time.perf_counter() - t0
            self.served += spent
            if code:
                beat[1], beat[0] = since + spent, code
            self.clock.resume(left)

    def _call(self, fn: Callable[[], Any]) -> tuple[Any, float]:
        team, clock = self.team, self.clock
        limit = clock.seconds
        beat = _heartbeat[0]
        outer = (beat[0], beat[1]) if beat is not None else (0, 0.0)  # a call this one is in
        served, self.served = self.served, 0.0  # a call this one is in: its own, kept
        t0 = time.perf_counter()
        try:
            if beat is not None:
                beat[1], beat[0] = time.monotonic(), TEAM_CODES[team]
            clock.arm()
            try:
                result = fn()
            finally:
                clock.disarm()
        except StepTimeout:
            raise StrategyFailed(team, "timeout",
                                 f"{team.value} exceeded the time limit of {limit} s") from None
        except StrategyFailed:
            raise
        except KeyboardInterrupt:
            if user_interrupted():
                raise
            exc = KeyboardInterrupt("raised by the strategy")
            raise StrategyFailed(team, "strategy_error", _describe(team, exc)) from None
        except BaseException as exc:  # SystemExit, GeneratorExit, anything a strategy raises
            raise StrategyFailed(team, "strategy_error", _describe(team, exc)) from None
        finally:
            if beat is not None:
                beat[0] = 0
                if outer[0]:  # the outer call's team is watched again, from its start
                    beat[1], beat[0] = outer[1], outer[0]
        elapsed = time.perf_counter() - t0 - self.served
        self.served = served
        if limit is not None and elapsed > limit:
            raise StrategyFailed(team, "timeout", f"{team.value} took {elapsed:.3f} s, over "
                                                  f"the time limit of {limit} s")
        self.used += elapsed
        if self.clock.budget is not None and self.used > self.clock.budget:
            raise StrategyFailed(team, "timeout", f"{team.value} used up its thinking time "
                                                  f"for the match ({self.clock.budget:g} s)")
        return result, elapsed

    def start(self, arena: Arena, rng: np.random.Generator,
              oracle: Callable[[int], np.ndarray | None] | None) -> None:
        """Make the strategy here and start it on a replica of the arena."""
        def begin() -> Strategy:
            strategy = self.recipe.make()
            if oracle is not None:
                strategy.enemy_script = oracle  # type: ignore[method-assign,assignment]
            strategy.start(arena.replica(self.team.value), self.team, rng)
            return strategy

        self.strategy, _ = self._call(begin)

    def step(self, obs: Observation) -> tuple[np.ndarray, dict[str, Any], float]:
        """One ``step``, its answer read under the time limit too."""
        assert self.strategy is not None
        strategy, team = self.strategy, self.team
        (dest, figures, size, exact), elapsed = self._call(
            lambda: read_answer(team, strategy.step(obs)))
        return dest, self.tally(figures, size, exact), elapsed

    def script(self, obs: Observation, horizon: int) -> np.ndarray | None:
        """The strategy's ``script``; a fault is kept for ``check`` (the caller is the other
        team, whose code must not be able to swallow it)."""
        if self.strategy is None or self.failure is not None:
            return None
        strategy, team = self.strategy, self.team
        try:
            plan, _ = self._call(lambda: read_script(team, strategy.script(obs, horizon),
                                                     horizon, len(obs.own)))
        except StrategyFailed as failure:
            self.failure = failure
            return None
        return plan


# -- the isolated seat ----------------------------------------------------------------------------


def pack_observation(obs: Observation) -> bytes:
    """An observation as flat int64 bytes: step, unit counts, then the six arrays."""
    head = np.array([obs.step, len(obs.own), len(obs.enemy)], dtype=np.int64)
    return np.concatenate([head, obs.own, obs.own_active, obs.enemy, obs.enemy_active,
                           obs.enemy_prev, obs.own_prev]).astype(np.int64).tobytes()


def unpack_observation(data: bytes) -> Observation:
    """The inverse of ``pack_observation``."""
    flat = np.frombuffer(data, dtype=np.int64)
    step, n, m = (int(v) for v in flat[:3])
    _, own, own_on, enemy, enemy_on, enemy_prev, own_prev = np.split(
        flat, np.cumsum([3, n, n, m, m, m]))
    return observe(step, own, own_on.astype(bool), enemy, enemy_on.astype(bool), enemy_prev,
                   own_prev)


SECRET_FIELDS = ("seed", "arena", "matches")
"""The fields of a seat's request that only its own child gets, over its own connection:
its generator's seed, its team's copy of the arena, the arenas a probe checks."""


def secrets(request: dict[str, Any]) -> bytes:
    """The engine's first message to a seat's child: the request's ``SECRET_FIELDS``."""
    return b"B" + json.dumps({k: request[k] for k in SECRET_FIELDS if k in request}).encode()


def play_child(conn: Connection, recipe: Recipe, team: Team, request: dict[str, Any]) -> None:
    """The body of an isolated strategy's process, a child of the sandbox's template that
    has fenced itself (``tournament.play.sandbox``): make the strategy while its secrets
    (``secrets``) come from the engine, start it on the arena they carry, answer the
    engine's calls. It reports nothing about itself that the engine believes: the engine
    times it, checks its answers and decides how the match ended."""
    if request.get("probe"):
        request = _with_secrets(conn, request)
        matches = [(arena_from_fields(a), int(m)) for a, m in request["matches"]]
        seen = Team(request["as"]) if request.get("as") else None
        conn.send_bytes(json.dumps(_made(recipe, matches, seen)).encode())
        return
    made: Strategy | BaseException
    try:  # its constructor needs nothing of the match; a fault is told once the secrets came
        made = recipe.make()
    except BaseException as exc:
        made = exc
    board = request.get("board")
    shown = arena_from_fields(board) if board else None  # built while the secrets come
    request = _with_secrets(conn, request)
    arena = shown if shown is not None and request["arena"] == board else arena_from_fields(
        request["arena"])
    rng = np.random.default_rng(int(request["seed"]))
    try:
        if isinstance(made, BaseException):
            raise made
        strategy = made
        if request.get("oracle"):
            strategy.enemy_script = _oracle(  # type: ignore[method-assign,assignment]
                conn, team, strategy, request.get("memory_limit"))
        strategy.start(arena, team, rng)
        conn.send_bytes(b"D{}")
        while True:
            msg = conn.recv_bytes()
            kind = msg[:1]
            if kind == b"S":
                dest, figures, _, _ = read_answer(team, strategy.step(
                    unpack_observation(msg[1:])))
                conn.send_bytes(b"D" + json.dumps({"d": jsonable(dest), "f": figures}).encode())
            elif kind == b"C":
                _tell(conn, team, strategy, msg)
            else:
                break
    except StrategyFailed as failure:
        _send_failure(conn, failure.status, str(failure))
    except BaseException as exc:
        _send_failure(conn, *_fault(team, exc, request.get("memory_limit")))
        raise


def _tell(conn: Connection, team: Team, strategy: Strategy, msg: bytes) -> None:
    """Answer the engine's request (``C``) for the strategy's script."""
    horizon = int(np.frombuffer(msg[1:9], dtype=np.int64)[0])
    obs = unpack_observation(msg[9:])
    plan = read_script(team, strategy.script(obs, horizon), horizon, len(obs.own))
    conn.send_bytes(b"R" + json.dumps(jsonable(plan)).encode())


def _oracle(conn: Connection, team: Team, strategy: Strategy, memory_limit: int | None
            ) -> Callable[[int], np.ndarray | None]:
    """A child's ``enemy_script``: asked of the engine, which may ask the strategy's own
    script meanwhile (both teams granted the oracle: the enemy's script asks it)."""
    def ask(horizon: int) -> np.ndarray | None:
        conn.send_bytes(b"O" + json.dumps(int(horizon)).encode())
        while (msg := conn.recv_bytes())[:1] == b"C":
            try:
                _tell(conn, team, strategy, msg)
            except BaseException as exc:  # told, and the end: its step cannot swallow it
                _send_failure(conn, *_fault(team, exc, memory_limit))
                os._exit(1)
        plan = json.loads(msg[1:])
        return None if plan is None else readonly(np.array(plan, dtype=np.int64))

    return ask


def _fault(team: Team, exc: BaseException, memory_limit: int | None) -> tuple[str, str]:
    """The status and message a child tells of a fault of its strategy's."""
    if isinstance(exc, StrategyFailed):
        return exc.status, str(exc)
    return "strategy_error", _describe(team, exc, memory_limit)


def _with_secrets(conn: Connection, request: dict[str, Any]) -> dict[str, Any]:
    """``request`` with the seat's secrets, the engine's first message (``secrets``)."""
    first = conn.recv_bytes(MAX_MESSAGE)
    if first[:1] != b"B":
        raise ValueError("the engine's first message carries the seat's secrets")
    told = json.loads(first[1:])
    return {**request, **{k: v for k, v in told.items() if k in SECRET_FIELDS}}


def _send_failure(conn: Connection, status: str, message: str) -> None:
    with suppress(BaseException):
        conn.send_bytes(b"E" + json.dumps({"status": status, "message": message}).encode())


PONDERING = 5_000_000
"""CPU nanoseconds a sandboxed child may use between its calls over a match (and 100,000 a
call more: its own serving of each call's end and start, about 1 to 32 microseconds a call
for the built-ins, is counted too): one that uses more is frozen between its calls from then
on, so that it thinks on its own time only and slows no other seat. Freezing costs about
0.5 ms a call on cgroup v1, so an honest child is not frozen."""
PONDERING_PER_CALL = 100_000


class ProcessSeat(Seat):
    """The strategy plays in a child of the sandbox's template (``tournament.play.sandbox``): a
    process that never held match state, fenced as the machine allows, killed at the time
    limit and when the match ends."""

    def __init__(self, recipe: Recipe, team: Team, time_limit: float | None,
                 memory_limit: int | None = DEFAULT_MEMORY_LIMIT, *,
                 require_sandbox: bool = False, match_budget: float | None = MATCH_BUDGET
                 ) -> None:

        if not hasattr(os, "fork") or not hasattr(socket, "send_fds"):
            raise OSError("process isolation needs POSIX (os.fork and file descriptor passing)")
        if require_sandbox and protections().level != "sandbox":
            raise OSError("isolation 'sandbox' needs bubblewrap (Debian/Ubuntu package "
                          "'bubblewrap'); missing: " + "; ".join(protections().missing))
        self.recipe, self.team, self.label = recipe, team, recipe.label
        self.granted = recipe.oracle
        self.time_limit, self.memory_limit = time_limit, memory_limit
        self.match_budget = match_budget
        self.used = 0.0
        self.handle: int | None = None
        self.template: Any = None
        self.reserved: socket.socket | None = None
        self.secrets: bytes | None = None
        self.conn: Connection | None = None
        self.oracle: Callable[[int], np.ndarray | None] | None = None
        self.freezer: list[str] = []
        """The files that freeze the child (``cgroups.freeze``)."""
        self.usage: int | None = None
        """An open descriptor of the file that counts the child's CPU time."""
        self.left: int | None = None
        """The child's CPU nanoseconds when its last call ended."""
        self.between = self.calls = self.depth = 0
        """CPU nanoseconds the child used between its calls, in all; the calls counted; how
        many of its calls are under way (one inside another where both teams are granted the
        oracle)."""
        self.frozen_between = False
        """Whether the child is frozen between its calls (from the call after it used more
        than ``PONDERING`` there)."""

    def request(self, arena: Arena, rng: np.random.Generator, granted: bool
                ) -> dict[str, Any]:
        """What this seat's child needs: the public part the template makes it from
        (``tournament.play.sandbox.PUBLIC_FIELDS``, with ``board``, the arena as both teams
        see it), and its secrets (``SECRET_FIELDS``), sent to the child alone."""
        seed = rng.bit_generator.seed_seq.entropy  # type: ignore[attr-defined]
        return {"spec": self.recipe.spec, "source": self.recipe.source,
                "label": self.recipe.label, "team": self.team.value,
                "board": arena.replica(Team.DEFENDER.value).to_dict(),
                "arena": arena.replica(self.team.value).to_dict(), "seed": int(seed),
                "oracle": granted, "memory_limit": self.memory_limit,
                "cpu_limit": self.match_budget}

    @staticmethod
    def reserve(seats: Sequence[tuple[ProcessSeat, dict[str, Any]]]) -> None:
        """Ask the template for the children of several seats in one exchange (a match's
        two, while its spares are ready); a seat whose child could not be had fails when
        it starts."""

        try:
            for seat, _ in seats:
                if seat.recipe.source:
                    expose_module(seat.recipe.source[0])
            template = shared_template()
            children = template.start_children([request for _, request in seats])
        except (SandboxError, OSError):
            return
        for (seat, request), (sock, handle) in zip(seats, children, strict=True):
            seat.template, seat.handle, seat.reserved = template, handle, sock
            seat.secrets = secrets(request)
            seat._watch(*template.freezer(handle))

    def start(self, arena: Arena, rng: np.random.Generator,
              oracle: Callable[[int], np.ndarray | None] | None) -> None:
        """Ask the template for a child (unless one is reserved); it makes the strategy and
        starts it."""

        sock, told = self.reserved, self.secrets
        self.reserved = self.secrets = None
        if sock is None or told is None:
            for attempt in (1, 2):
                try:
                    if self.recipe.source:
                        expose_module(self.recipe.source[0])
                    self.template = shared_template()
                    request = self.request(arena, rng, oracle is not None)
                    sock, self.handle = self.template.start_child(request)
                    told = secrets(request)
                    self._watch(*self.template.freezer(self.handle))
                    break
                except (SandboxError, OSError) as exc:
                    # The tool's failure, not the strategy's (its code has not run yet): once
                    # more (a dead template is started anew), then the match is the tool's
                    # error, which no table scores and the next run plays again.
                    if attempt == 2:
                        raise SandboxError(f"{self.team.value}'s sandbox could not start it: "
                                           f"{exc}") from None
        assert sock is not None
        self.conn, self.oracle = Connection(sock.detach()), oracle
        os.set_blocking(self.conn.fileno(), False)  # sent to within a limit (``_send``)
        self.frames = Frames(self.conn.fileno(), MAX_MESSAGE)
        self._exchange(told)

    def _watch(self, freezer: list[str], usage: str | None) -> None:
        """Watch the child's CPU time between its calls, to freeze it there if it thinks on
        the enemy's time (where the machine can freeze it)."""
        self.freezer = freezer
        if freezer and usage:
            with suppress(OSError):
                self.usage = os.open(usage, os.O_RDONLY | os.O_CLOEXEC)

    def _between_calls(self, ended: bool) -> None:
        """At a call's start (``ended`` False) and end: thaw or freeze a child frozen between
        its calls; else count the CPU it used since its last call ended. A call made inside
        another of the child's (both teams granted the oracle) is no new call."""
        self.depth += -1 if ended else 1
        if self.depth != (0 if ended else 1):
            return
        if self.frozen_between:
            freeze(self.freezer, ended)
        elif self.usage is not None:
            now = read_usage(self.usage)
            if ended:
                self.left = now
            elif self.left is not None and now >= 0 and self.left >= 0:
                self.between += now - self.left
                self.calls += 1
                self.frozen_between = self.between > PONDERING + PONDERING_PER_CALL * self.calls

    def _fail(self, status: str, message: str) -> StrategyFailed:
        self.close()
        return StrategyFailed(self.team, status, message)

    def _exchange(self, message: bytes | None) -> tuple[dict[str, Any] | list[Any] | None, float]:
        """Send ``message`` (None: just wait) and wait for the answer under the time limit,
        serving oracle requests on the way."""
        assert self.conn is not None
        team, limit = self.team, self.time_limit
        self._between_calls(ended=False)
        t0 = time.perf_counter()
        try:
            if message is not None:
                self._send(message, t0, limit)
            while True:
                # A message begun but not finished by the time limit is none: a timeout.
                if (reply := self.frames.pop()) is None:
                    if not self._wait(t0, limit):
                        raise self._fail("timeout", f"{team.value} exceeded the time limit "
                                                    f"of {limit} s (its process was killed)")
                    self.frames.feed()
                    continue
                kind, body = reply[:1], reply[1:]
                if kind == b"O" and self.oracle is not None:
                    t0 += self._serve(body, t0, limit)  # the enemy's time, not this seat's
                    continue
                data = json.loads(body)
                if kind == b"E":
                    # The child's word on how it failed is a claim: the status is one of the
                    # faults it may own, never a better one.
                    status = data.get("status") if isinstance(data, dict) else None
                    status = status if status in ("illegal_move", "strategy_error") else (
                        "strategy_error")
                    raise self._fail(status, clean(data.get("message", "") if isinstance(
                        data, dict) else "", MAX_TEXT))
                if kind in (b"D", b"R"):
                    elapsed = time.perf_counter() - t0
                    self._between_calls(ended=True)
                    self.used += elapsed
                    if self.match_budget is not None and self.used > self.match_budget:
                        raise self._fail("timeout", f"{team.value} used up its thinking time "
                                         f"for the match ({self.match_budget:g} s)")
                    return data, elapsed
                raise self._fail("strategy_error", f"{team.value}: unexpected message from "
                                                   "its process")
        except StrategyFailed:
            raise
        except (EOFError, OSError) as exc:
            if isinstance(exc, OSError) and "bad message length" in str(exc):
                raise self._fail("strategy_error", f"{team.value} sent a message over "
                                                   f"{MAX_MESSAGE} bytes") from None
            raise self._fail("crash", f"{team.value}'s process died ({self._death()})"
                             ) from None
        except Exception as exc:  # what the child sent could not be read: its fault
            raise self._fail("strategy_error", f"{team.value} sent an answer that could not "
                             f"be read ({type(exc).__name__}: {clean(str(exc), 200)})"
                             ) from None

    def _send(self, data: bytes, t0: float, limit: float | None) -> None:
        """Send ``data`` to the child as ``Connection.send_bytes`` frames it, within the
        call's time limit from ``t0``: a child that does not take what the engine sends (it
        asks the oracle and reads no answer, or sleeps before reading its secrets) fills its
        socket's buffer and times out; it never stalls the engine."""
        assert self.conn is not None
        fd = self.conn.fileno()  # non-blocking since the child was started
        left = memoryview(len(data).to_bytes(4, "big", signed=True) + data)
        while left:
            try:
                left = left[os.write(fd, left):]
                continue
            except BlockingIOError:
                pass
            wait = None if limit is None else limit - (time.perf_counter() - t0)
            if wait is not None and wait <= 0:
                raise self._fail("timeout", f"{self.team.value} did not take what the "
                                 f"engine sent it within the time limit of {limit} s "
                                 "(its process was killed)")
            poller = select.poll()
            poller.register(fd, select.POLLOUT)
            poller.poll(None if wait is None else max(1, math.ceil(wait * 1000)))

    def _serve(self, body: bytes, t0: float, limit: float | None) -> float:
        """Tell the child the enemy's script it asked for (``body``: the horizon), within the
        call's time limit (from ``t0``, the enemy's time left out); the seconds the enemy's
        script took."""
        assert self.oracle is not None
        team, horizon = self.team, json.loads(body)
        if type(horizon) is not int or not 1 <= horizon <= MAX_HORIZON:
            raise self._fail("strategy_error", f"{team.value} asked the oracle for a horizon "
                             f"of {_show(horizon)} (1 to {MAX_HORIZON})")
        served = time.perf_counter()
        plan = self.oracle(horizon)
        spent = time.perf_counter() - served
        if self.conn is None:  # its own script, asked meanwhile, failed
            raise self.failure or StrategyFailed(team, "crash", f"{team.value}'s process is gone")
        self._send(b"R" + json.dumps(jsonable(plan)).encode(), t0 + spent, limit)
        return spent

    def _wait(self, t0: float, limit: float | None) -> bool:
        """Wait for a message until ``t0 + limit``: a short spin first (most answers come
        within a fraction of a millisecond, and waking up costs more), then blocking."""
        spin_until = time.perf_counter() + SPIN
        while time.perf_counter() < spin_until:
            if self.frames.ready(0):
                return True
        if limit is None:
            return self.frames.ready(None)
        left = limit - (time.perf_counter() - t0)
        return left > 0 and self.frames.ready(max(1, math.ceil(left * 1000)))

    def _death(self) -> str:
        """How the strategy's process ended (asked of the template), then closed."""
        how = None
        if self.template is not None and self.handle is not None:
            how = self.template.ended(self.handle)
        self.close()
        return how or "it closed its connection or was killed"

    def step(self, obs: Observation) -> tuple[np.ndarray, dict[str, Any], float]:
        """Send a copy of the observation; read back the decision (plain JSON)."""
        if self.conn is None:
            raise StrategyFailed(self.team, "crash", f"{self.team.value}'s process is gone")
        data, elapsed = self._exchange(b"S" + pack_observation(obs))
        if not isinstance(data, dict) or not isinstance(data.get("f", {}), dict):
            raise self._fail("strategy_error", f"{self.team.value}: malformed answer")
        # Cleaned here too: what the child sent is its word, not what its side cleaned.
        try:
            figures, size, exact = sized(self.team, jsonable(data.get("f") or {}))
        except StrategyFailed:
            raise self._fail("strategy_error", f"{self.team.value} reported figures over "
                                               f"{MAX_FIGURES} bytes for one step") from None
        try:
            dest = np.array(data.get("d"))
        except ValueError as exc:
            raise StrategyFailed(self.team, "illegal_move", f"{self.team.value}: orders are "
                                 f"not a sequence of sector ids: {exc}") from None
        return dest, self.tally(figures, size, exact), elapsed

    def script(self, obs: Observation, horizon: int) -> np.ndarray | None:
        """Ask the strategy's process for its script; a fault is kept for ``check``."""
        if self.conn is None or self.failure is not None:
            return None
        head = np.array([horizon], dtype=np.int64).tobytes()
        try:
            plan, _ = self._exchange(b"C" + head + pack_observation(obs))
            return read_script(self.team, plan, horizon, len(obs.own))
        except StrategyFailed as failure:
            self.failure = failure
            return None

    def close(self) -> None:
        """Kill the strategy's process and every process it started."""
        self.secrets = None
        if self.reserved is not None:
            self.reserved.close()
            self.reserved = None
        if self.conn is not None:
            self.conn.close()
            self.conn = None
        if self.usage is not None:
            os.close(self.usage)
            self.usage = None
        if self.handle is not None and self.template is not None:
            self.template.kill(self.handle)
            self.handle = None


def make_seat(recipe: Recipe, team: Team, isolation: str, clock: Clock,
              memory_limit: int | None = DEFAULT_MEMORY_LIMIT) -> Seat:
    """The seat ``recipe`` plays in under ``isolation``."""
    if isolation not in ISOLATIONS:
        raise ValueError(f"isolation must be one of {', '.join(ISOLATIONS)}, not {isolation!r}")
    if isolation == "sandbox" and recipe.spec is None and recipe.source is None:
        raise ValueError(f"isolation 'sandbox' plays strategies made from a spec; "
                         f"{recipe.label!r} was handed over as an object")
    if recipe.isolated(isolation):
        return ProcessSeat(recipe, team, clock.seconds, memory_limit,
                           require_sandbox=isolation == "sandbox", match_budget=clock.budget)
    return LocalSeat(recipe, team, clock)


def _made(recipe: Recipe, matches: Sequence[tuple[Arena, int]],
          team: Team | None = None) -> str | None:
    """Why the recipe's strategy cannot play (cannot be made, reads an ungranted oracle, or
    refuses one of the (arena, max_steps) it is to play as ``team``; None: as a defender,
    shown no scripted path)."""

    seen = (team or Team.DEFENDER).value
    try:
        strategy = recipe.make()
        reads = bool(strategy.uses_oracle)
        for arena, max_steps in matches:
            fault = strategy.check_arena(arena.replica(seen), max_steps)
            if fault:
                return f"strategy {recipe.label!r}: {fault}"
    except TournamentError as exc:
        return str(exc)
    except BaseException as exc:
        return (f"strategy {recipe.label!r}: making it raised {type(exc).__name__}: {exc}"
                f"{_where(exc)}")
    if reads and not recipe.oracle:
        return (f"strategy {recipe.label!r} reads the enemy's script (an oracle predictor): "
                "grant it with oracle=true")
    return None


def probe(recipe: Recipe, isolation: str, matches: Sequence[tuple[Arena, int]] = (),
          timeout: float = 60.0, team: Team | None = None) -> str | None:
    """Make the strategy once, as it will be made for play (under isolation: in a throwaway
    process, so its constructor never runs here), and ask it about the (arena, max_steps)
    it is to play as ``team`` (its arena replica as that team sees it); the fault, or None."""
    if not recipe.isolated(isolation):
        return _made(recipe, matches, team)

    if recipe.source:
        expose_module(recipe.source[0])
    request = {"spec": recipe.spec, "source": recipe.source, "label": recipe.label,
               "team": None, "as": team.value if team else None, "probe": True, "matches": [
        (arena.replica((team or Team.DEFENDER).value).to_dict(), max_steps)
        for arena, max_steps in matches],
        "memory_limit": DEFAULT_MEMORY_LIMIT, "cpu_limit": timeout}
    try:
        sock, handle = shared_template().start_child(request)
    except (SandboxError, OSError) as exc:
        return f"strategy {recipe.label!r}: the sandbox could not start it: {exc}"
    conn = Connection(sock.detach())
    try:
        conn.send_bytes(secrets(request))
        message = Frames(conn.fileno(), MAX_MESSAGE).receive(time.monotonic() + timeout)
        if message is None:
            return f"strategy {recipe.label!r}: making it took more than {timeout:.0f} s"
        answer = json.loads(message)
        return None if answer is None else clean(str(answer))
    except (EOFError, OSError):
        return f"strategy {recipe.label!r}: making it ended its process"
    except Exception as exc:  # its answer could not be read
        return f"strategy {recipe.label!r}: its answer could not be read ({type(exc).__name__})"
    finally:
        conn.close()
        shared_template().kill(handle)
