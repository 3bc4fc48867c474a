"""The simple engine: plays one match on the sector grid, step by step (SPEC section 1)."""

from __future__ import annotations

import functools
import math
import platform
import signal
import threading
import time
import traceback
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

import tournament
from tournament.arena import Arena
from tournament.game import GameState, IllegalMove
from tournament.record import MatchRecord
from tournament.strategy import Decision, Observation, Strategy, Team

DEFAULT_TIME_LIMIT = 10.0
"""Seconds a strategy may take over one step (or over ``start``) before it loses on time."""


class StepTimeout(BaseException):
    """Raised inside a strategy that ran past its time limit (a BaseException, so a strategy's
    ``except Exception`` cannot swallow it)."""


class _StrategyFailed(Exception):
    def __init__(self, team: Team, status: str, message: str) -> None:
        self.team = team
        self.status = status
        super().__init__(message)


def _alarm(signum: int, frame: Any) -> None:
    raise StepTimeout()


class _Clock:
    """Per-call time limit: SIGALRM interrupts a step where signals allow (POSIX main thread);
    elsewhere the limit is checked after the call returns."""

    def __init__(self, seconds: float | None) -> None:
        self.seconds = seconds
        self.armed = (
            seconds is not None
            and hasattr(signal, "setitimer")
            and threading.current_thread() is threading.main_thread()
        )
        self.previous: Any = None

    def __enter__(self) -> _Clock:
        if self.armed:
            self.previous = signal.signal(signal.SIGALRM, _alarm)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.armed:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self.previous)

    @contextmanager
    def limit(self):
        """Run the block under the time limit."""
        if not self.armed:
            yield
            return
        signal.setitimer(signal.ITIMER_REAL, max(self.seconds, 1e-6))  # 0 would disarm it
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)


@functools.cache
def versions() -> dict[str, str]:
    """Versions of the software that produced a record."""
    import scipy

    return {
        "tournament": tournament.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }


@dataclass(frozen=True)
class MatchStart:
    """What every engine derives from a match's seed before the first step."""

    seed: int
    max_steps: int
    defender_rng: np.random.Generator
    attacker_rng: np.random.Generator
    network_rng: np.random.Generator
    defenders: np.ndarray
    attackers: np.ndarray


def start_match(arena: Arena, seed: int, max_steps: int | None) -> MatchStart:
    """Check the seed and draw, from independent streams of it, the starts and the
    generators of the defender, the attacker and (for engines that have one) the network."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, not {seed!r}")
    starts, d_rng, a_rng, net_rng = (np.random.default_rng(c)
                                     for c in np.random.SeedSequence(int(seed)).spawn(4))
    return MatchStart(int(seed), arena.max_steps if max_steps is None else max_steps, d_rng,
                      a_rng, net_rng, arena.defenders.sample(starts),
                      arena.attackers.sample(starts))


def link_scripts(defender: Strategy, attacker: Strategy) -> dict[Team, Observation]:
    """Let each strategy ask for the enemy's script (oracle predictors), as of the enemy's
    current observation; the engine keeps that observation in the returned dict."""
    seen: dict[Team, Observation] = {}
    defender.enemy_script = lambda h: attacker.script(seen[Team.ATTACKER], h)  # type: ignore[method-assign]
    attacker.enemy_script = lambda h: defender.script(seen[Team.DEFENDER], h)  # type: ignore[method-assign]
    return seen


def _freeze(array: np.ndarray) -> np.ndarray:
    out = array.copy()
    out.setflags(write=False)
    return out


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return repr(value)


class StrategyCaller:
    """Calls into strategies under the time limit; what goes wrong becomes _StrategyFailed."""

    def __init__(self, clock: _Clock) -> None:
        self.clock = clock

    def __call__(self, team: Team, fn: Callable[[], Any]) -> tuple[Any, float]:
        """``fn()`` and its wall time."""
        limit = self.clock.seconds
        t0 = time.perf_counter()
        try:
            with self.clock.limit():
                result = fn()
        except StepTimeout:
            raise _StrategyFailed(
                team, "timeout", f"{team.value} exceeded the time limit of {limit} s"
            ) from None
        except Exception as exc:
            tb = traceback.format_exception(type(exc), exc, exc.__traceback__)
            raise _StrategyFailed(
                team, "strategy_error",
                f"{team.value} raised {type(exc).__name__}: {exc}\n{''.join(tb[-3:]).rstrip()}",
            ) from None
        elapsed = time.perf_counter() - t0
        if limit is not None and elapsed > limit:
            raise _StrategyFailed(
                team, "timeout", f"{team.value} took {elapsed:.3f} s, over the time limit of "
                                 f"{limit} s",
            )
        return result, elapsed


def decision_parts(result: Any) -> tuple[Any, dict[str, Any]]:
    """(destinations, figures) of whatever a strategy's step returned."""
    if isinstance(result, Decision):
        return result.destinations, (_jsonable(result.figures) if result.figures else {})
    return result, {}


def play_match(
    arena: Arena,
    defender: Strategy,
    attacker: Strategy,
    seed: int,
    *,
    time_limit: float | None = DEFAULT_TIME_LIMIT,
    max_steps: int | None = None,
    on_step: Callable[[GameState], None] | None = None,
) -> MatchRecord:
    """Play one match and return its record; a failing strategy ends it, never the caller."""
    begin = start_match(arena, seed, max_steps)
    seed, max_steps = begin.seed, begin.max_steps
    d_rng, a_rng = begin.defender_rng, begin.attacker_rng
    d_start, a_start = begin.defenders, begin.attackers
    state = GameState(arena, d_start, a_start)
    players = {Team.DEFENDER: defender, Team.ATTACKER: attacker}
    times: dict[str, list[float]] = {Team.DEFENDER.value: [], Team.ATTACKER.value: []}
    figures: dict[str, list[dict[str, Any]]] = {Team.DEFENDER.value: [], Team.ATTACKER.value: []}
    d_path, a_path = [d_start.tolist()], [a_start.tolist()]
    status, end, message, at_fault = "normal", "max_steps", None, None

    clock = _Clock(time_limit)
    call = StrategyCaller(clock)
    seen = link_scripts(defender, attacker)
    try:
        clock.__enter__()
        for team, rng in ((Team.DEFENDER, d_rng), (Team.ATTACKER, a_rng)):
            player = players[team]
            call(team, lambda p=player, t=team, r=rng: p.start(arena, t, r))
        d_prev, a_prev = state.defenders, state.attackers
        all_active = np.ones(len(state.defenders), dtype=bool)
        all_active.setflags(write=False)
        while state.step < max_steps:
            if state.over:
                end = "all_inactive"
                break
            d_pos, a_pos = _freeze(state.defenders), _freeze(state.attackers)
            a_active = _freeze(state.active)
            d_prev_f, a_prev_f = _freeze(d_prev), _freeze(a_prev)
            d_obs = Observation(state.step, d_pos, all_active, a_pos, a_active, a_prev_f, d_prev_f)
            a_obs = Observation(state.step, a_pos, a_active, d_pos, all_active, d_prev_f, a_prev_f)
            orders = {}
            seen[Team.DEFENDER], seen[Team.ATTACKER] = d_obs, a_obs
            for team, obs in ((Team.DEFENDER, d_obs), (Team.ATTACKER, a_obs)):
                result, elapsed = call(team, lambda p=players[team], o=obs: p.step(o))
                dest, info = decision_parts(result)
                times[team.value].append(elapsed)
                figures[team.value].append(info)
                orders[team] = dest
            d_prev, a_prev = state.defenders, state.attackers
            try:
                state.advance(orders[Team.DEFENDER], orders[Team.ATTACKER])
            except IllegalMove as exc:
                raise _StrategyFailed(
                    exc.team, "illegal_move", f"{exc.team.value}: {exc}"
                ) from None
            d_path.append(state.defenders.tolist())
            a_path.append(state.attackers.tolist())
            if on_step is not None:
                on_step(state)
        else:
            end = "all_inactive" if state.over else "max_steps"
    except _StrategyFailed as failure:
        status = end = failure.status
        message = str(failure)
        at_fault = failure.team.value
    finally:
        clock.__exit__()

    return MatchRecord(
        arena=arena.name,
        arena_digest=arena.digest,
        width=arena.width,
        defender=defender.label,
        attacker=attacker.label,
        seed=seed,
        rules=arena.rules.to_dict(),
        max_steps=max_steps,
        time_limit=time_limit,
        status=status,
        end=end,
        message=message,
        at_fault=at_fault,
        steps=state.step,
        defender_positions=d_path,
        attacker_positions=a_path,
        events=list(state.events),
        planning_time=times,
        figures=figures,
        versions=dict(versions()),
    )
