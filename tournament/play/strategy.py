"""The strategy interface: what every planner, built-in or plugin, implements."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from tournament.game.arena import Arena
from tournament.game.team import Team
from tournament.params import Configurable


@dataclass(frozen=True)
class Observation:
    """What a strategy is told at the start of each step (arrays are read-only)."""

    step: int
    """Steps played so far (0 on the first call)."""
    own: np.ndarray
    """Sector of each own unit, in unit order."""
    own_active: np.ndarray
    """Which own units are still active (defenders always are)."""
    enemy: np.ndarray
    """Sector of each enemy unit."""
    enemy_active: np.ndarray
    """Which enemy units are still active."""
    enemy_prev: np.ndarray
    """Sector of each enemy unit one step earlier (equal to ``enemy`` on the first step)."""
    own_prev: np.ndarray
    """Sector of each own unit one step earlier (equal to ``own`` on the first step)."""


def observe(step: int, own: np.ndarray, own_active: np.ndarray, enemy: np.ndarray,
            enemy_active: np.ndarray, enemy_prev: np.ndarray, own_prev: np.ndarray
            ) -> Observation:
    """An observation whose arrays are read-only copies of the team's own (views of two
    sealed buffers: positions and flags)."""
    n, m = len(own), len(enemy)
    sectors = np.frombuffer(np.concatenate((own, enemy, enemy_prev, own_prev)).astype(
        np.int64, copy=False).tobytes(), np.int64)  # ``readonly``, for flat arrays
    flags = np.frombuffer(np.concatenate((own_active, enemy_active)).astype(
        bool, copy=False).tobytes(), bool)
    return _made(step, sectors, flags, n, m)


_new = object.__new__


def _made(step: int, sectors: np.ndarray, flags: np.ndarray, n: int, m: int) -> Observation:
    obs = _new(Observation)  # the frozen dataclass's __init__, at a third of its cost
    obs.__dict__.update(step=step, own=sectors[:n], own_active=flags[:n],
                        enemy=sectors[n:n + m], enemy_active=flags[n:],
                        enemy_prev=sectors[n + m:n + 2 * m], own_prev=sectors[n + 2 * m:])
    return obs


def observe_both(step: int, defenders: np.ndarray, defenders_active: np.ndarray,
                 attackers: np.ndarray, attackers_active: np.ndarray,
                 defenders_prev: np.ndarray, attackers_prev: np.ndarray
                 ) -> tuple[Observation, Observation]:
    """The defender's and the attacker's ``observe`` of one true state, each over buffers
    of its own (both made by one copy, then split)."""
    n, m = len(defenders), len(attackers)
    sectors = np.concatenate((defenders, attackers, attackers_prev, defenders_prev, attackers,
                              defenders, defenders_prev, attackers_prev)).astype(
        np.int64, copy=False).tobytes()
    flags = np.concatenate((defenders_active, attackers_active, attackers_active,
                            defenders_active)).astype(bool, copy=False).tobytes()
    cut, flag_cut = len(sectors) // 2, n + m
    return (_made(step, np.frombuffer(sectors[:cut], np.int64),
                  np.frombuffer(flags[:flag_cut], bool), n, m),
            _made(step, np.frombuffer(sectors[cut:], np.int64),
                  np.frombuffer(flags[flag_cut:], bool), m, n))


class Decision(NamedTuple):
    """A strategy's answer to one step: a destination per own unit and optional figures."""

    destinations: Sequence[int] | np.ndarray
    """One destination sector per own unit, in unit order; entries of inactive units are ignored."""
    figures: dict[str, Any] | None = None
    """Whatever the strategy reports about its step (LP build/solve time, LP size, ...)."""


class Strategy(Configurable):
    """Base class of every strategy.

    A subclass sets ``name`` (how tournaments and the command line call it), ``teams`` (the
    sides it can play) and a docstring whose first line describes it. Its parameters are the
    keyword arguments of ``__init__``, each with a type annotation and a default; a
    ``Parameters:`` section of the class docstring (``name: text`` lines) documents them.

    In a match the engine calls ``start`` once and then ``step`` once per step.
    """

    teams: ClassVar[tuple[Team, ...]] = (Team.DEFENDER, Team.ATTACKER)
    runs_user_code: ClassVar[bool] = False
    """True for a built-in strategy that runs code it is given (``policy``): under
    ``isolation = auto`` it then plays in a process of its own, like a plugin strategy."""

    arena: Arena
    team: Team
    rng: np.random.Generator

    def start(self, arena: Arena, team: Team, rng: np.random.Generator) -> None:
        """Called once before the first step; the default keeps the three on ``self``."""
        self.arena = arena
        self.team = team
        self.rng = rng

    def step(self, obs: Observation) -> Decision | Sequence[int] | np.ndarray:
        """Return a destination per own unit (or a ``Decision`` carrying figures too)."""
        raise NotImplementedError

    def script(self, obs: Observation, horizon: int) -> np.ndarray | None:
        """The sectors own units will take over the next ``horizon`` steps, if scripted.

        Shape (horizon, units). Strategies that follow a script (scripted paths, drones)
        return it; planners return None. The engine hands it to the enemy only where the
        tournament grants the enemy the oracle (``oracle = true``); nothing else reads it.
        """
        return None

    def enemy_script(self, horizon: int) -> np.ndarray | None:
        """The enemy's ``script`` for the next ``horizon`` steps: set by the engine only when
        this strategy is granted the oracle; None otherwise."""
        return None

    def check_arena(self, arena: Arena, max_steps: int) -> str | None:
        """Why this variant cannot play matches of ``max_steps`` on ``arena`` (None: it can);
        asked before a tournament's first match."""
        return None

    @property
    def uses_oracle(self) -> bool:
        """Whether this variant reads ``enemy_script`` (then it needs the oracle grant)."""
        return False
