"""The game as a PettingZoo ``ParallelEnv`` (one agent per unit) and, one team played by a
strategy inside it, as a Gymnasium ``Env`` of the other team (needs ``pip install -e '.[rl]'``).

Agents are ``defender_0``, ``attacker_2``, ...; each observes ``{"observation": float32
vector, "action_mask": int8 vector}`` (``tournament.play.encoding``) and acts with a discrete
move. One agent per unit, not per team: that is what multi-agent learners (independent or
centralised-critic) expect, and a team policy is the product of its units'. Rewards are the
team's, shared by its agents and zero-sum: +1 to the defenders and -1 to the attackers per
interception, the reverse per infiltration. An attacker's agent terminates when it is
intercepted or infiltrates; every agent when no attacker is left; the rest are truncated at the
arena's step limit. ``reset(seed=s)`` plays the match a tournament plays with seed ``s``.
An action is a move index, 0 (stay) to ``n_actions - 1``; anything else (an index out of
range, a fraction, a wrong number of actions, an unknown agent) is a ValueError that says
which. A legal index into an obstacle, the DZ (for defenders) or off the grid stays.
"""

from __future__ import annotations

import functools
from typing import Any, ClassVar

import numpy as np
from rich.console import Console

from tournament.rl import EXTRA_HINT, register_envs

try:
    import gymnasium
    from gymnasium import spaces
    from pettingzoo import ParallelEnv
except ImportError as exc:  # the rl extra is not installed: say which one to install
    raise ImportError(f"the learning environments need {exc.name or 'gymnasium'}, from the "
                      f"rl extra: {EXTRA_HINT}") from exc

from tournament.game.arena import Arena
from tournament.game.team import Team
from tournament.output.render import board
from tournament.play.encoding import checked_actions, n_actions, observation_size
from tournament.plugins.manager import shared_arena_registry, shared_strategy_registry
from tournament.rl.match import SteppedMatch

ENGINES = ("simple", "cornell")
"""The engines an environment plays on (``cornell`` takes options: ``cornell:latency=0.5``)."""


def _arena(arena: Arena | str) -> Arena:
    if isinstance(arena, Arena):
        return arena
    return shared_arena_registry().get(arena)


def _opponent(spec: Any, team: Team | None) -> Any:
    """A spec's recipe as a tournament makes it (a plugin, or a built-in with a plugin part,
    plays in the sandbox); a strategy object handed over plays as it is."""
    if spec is None or not isinstance(spec, str):
        return spec
    return shared_strategy_registry().recipe(spec, team)


def _fault_info(match: SteppedMatch) -> dict[str, Any]:
    """A step's info: the opponent's fault that ended the match, if one did."""
    if match.fault is None:
        return {}
    return {"fault": {"team": match.fault.team.value, "status": match.fault.status,
                      "message": str(match.fault)}}


class _Trace:
    """What ``tournament.output.render.board`` reads of a record, for a match in progress."""

    def __init__(self, match: SteppedMatch) -> None:
        self.steps = match.step_count
        self.defender_positions = [d for d, _ in match.path]
        self.attacker_positions = [a for _, a in match.path]
        self._events = list(match.events)

    def attacker_status(self, step: int) -> list[str]:
        status = ["active"] * len(self.attacker_positions[0])
        for e in self._events:
            if e.step <= step:
                status[e.attacker] = {"interception": "intercepted",
                                      "infiltration": "infiltrated"}[e.kind]
        return status


class _Board:
    """``render`` and ``close``, shared by both environments (each has ``match`` and
    ``render_mode``)."""

    match: SteppedMatch
    render_mode: str | None

    def render(self) -> str | None:
        """The board as text (``ansi``), or printed (``human``)."""
        if self.match.current is None:  # not reset yet
            return None
        text = board(self.match.arena, _Trace(self.match))  # type: ignore[arg-type]
        if (self.render_mode or "ansi") == "human":
            Console(emoji=False).print(text)
            return None
        return text.plain

    def close(self) -> None:
        """Release the opponent's seat."""
        self.match.close()


class RoboFlagParallelEnv(_Board, ParallelEnv):
    """RoboFlag as a PettingZoo parallel environment.

    Parameters:
        arena: an arena or the name of a registered one.
        engine: "simple" (the thesis's sector game) or "cornell" with options
            ("cornell:latency=0.5,drop=0.1", ``tournament.play.cornell.CornellOptions``); on the
            Cornell engine agents observe the newest state that reached their team.
        opponent: a strategy spec (or strategy) that plays ``opponent_team`` inside the
            environment; None: both teams are agents.
        opponent_team: "defender" or "attacker" (the team of ``opponent``).
        max_steps: the step limit (default the arena's).
        render_mode: "ansi" (``render()`` returns the board) or "human" (prints it).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["ansi", "human"],
                                          "name": "roboflag_v0", "is_parallelizable": True}

    def __init__(self, arena: Arena | str = "thesis-300", *, engine: str | dict = "simple",
                 opponent: Any = None, opponent_team: str | Team | None = None,
                 max_steps: int | None = None, render_mode: str | None = None) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be ansi or human, not {render_mode!r}")
        if opponent is not None and opponent_team is None:
            raise ValueError("give opponent_team (defender or attacker) with an opponent")
        team = None if opponent_team is None else Team(opponent_team)
        self.arena = _arena(arena)
        self.render_mode = render_mode
        self.match = SteppedMatch(self.arena, engine=engine,
                                  max_steps=max_steps, opponent=_opponent(opponent, team),
                                  opponent_team=team if opponent is not None else None)
        self.units = {t: list(range(self.arena.defenders.count if t is Team.DEFENDER
                                    else self.arena.attackers.count))
                      for t in self.match.free_teams}
        self.possible_agents = [f"{t.value}_{i}" for t, units in self.units.items()
                                for i in units]
        self.agents: list[str] = []
        self._seed_rng = np.random.default_rng()

    @functools.cache  # noqa: B019 -- the API wants the same object each call
    def observation_space(self, agent: str) -> spaces.Dict:
        """The agent's observation: its vector and its action mask."""
        team = Team(agent.split("_")[0])
        return spaces.Dict({
            "observation": spaces.Box(0.0, 1.0, (observation_size(self.arena, team),),
                                      np.float32),
            "action_mask": spaces.Box(0, 1, (n_actions(self.arena),), np.int8)})

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Discrete:
        """Stay or step to one of the neighbours."""
        return spaces.Discrete(n_actions(self.arena))

    def _observe(self) -> dict[str, dict[str, np.ndarray]]:
        out = {}
        for team in self.units:
            vectors, masks = self.match.encoded(team)
            for i in self.units[team]:
                name = f"{team.value}_{i}"
                if name in self.agents:
                    out[name] = {"observation": vectors[i], "action_mask": masks[i]}
        return out

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start a match; ``seed`` picks it as a tournament's seed does."""
        if seed is not None:
            self._seed_rng = np.random.default_rng(seed)
            match_seed = int(seed)
        else:
            match_seed = int(self._seed_rng.integers(0, 2**63 - 1))
        self.match.reset(match_seed)
        self.agents = list(self.possible_agents)
        return self._observe(), {a: {} for a in self.agents}

    def step(self, actions: dict[str, int]):
        """Every live agent's action (missing ones stay; an agent that is done acts no more).
        An unknown agent, or an action that is not a move index, is a ValueError."""
        unknown = sorted(set(actions) - set(self.possible_agents), key=str)
        if unknown:
            raise ValueError(f"actions: unknown agent {unknown[0]!r} (agents: "
                             f"{', '.join(self.possible_agents)})")
        orders = {}
        for team, units in self.units.items():
            names = [f"{team.value}_{i}" for i in units]
            given = [actions.get(name, 0) for name in names]
            try:
                orders[team] = checked_actions(self.arena, given, len(units), "actions")
            except ValueError:
                for name, value in zip(names, given, strict=True):  # which agent's it was
                    checked_actions(self.arena, [value], 1, f"actions[{name!r}]")
                raise
        reward = self.match.step(orders)
        over, cut = self.match.over, self.match.truncated
        done_attackers = self.match.attacker_done()
        terminations, truncations, rewards = {}, {}, {}
        for name in self.agents:
            team, i = Team(name.split("_")[0]), int(name.rsplit("_", 1)[1])
            rewards[name] = reward[team]
            terminations[name] = over or (team is Team.ATTACKER and bool(done_attackers[i]))
            truncations[name] = cut and not terminations[name]
        obs = self._observe()
        infos: dict[str, dict] = {a: _fault_info(self.match) for a in self.agents}
        self.agents = [a for a in self.agents if not (terminations[a] or truncations[a])]
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos


class RoboFlagTeamEnv(_Board, gymnasium.Env):
    """One team against a strategy, as a Gymnasium environment: the team's units act jointly.

    Observation ``{"observation": (units, size) float32, "action_mask": (units, actions)
    int8}``, action one move per unit (``MultiDiscrete``), reward the team's (see the module),
    terminated when no attacker is left (or, for attackers, when all of them are out of play),
    truncated at the step limit.

    Parameters:
        arena: an arena or the name of a registered one.
        team: "defender" or "attacker", the team that learns.
        opponent: the strategy spec of the other team (default ``scripted`` against defenders,
            ``assign`` against attackers).
        engine, max_steps, render_mode: as for ``RoboFlagParallelEnv``.
    """

    metadata: ClassVar[dict[str, Any]] = {  # type: ignore[misc]  # gymnasium: per instance
        "render_modes": ["ansi", "human"]}

    def __init__(self, arena: Arena | str = "thesis-300", team: str | Team = "defender", *,
                 opponent: Any = None, engine: str | dict = "simple", max_steps: int | None = None,
                 render_mode: str | None = None) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be ansi or human, not {render_mode!r}")
        self.team = Team(team)
        if opponent is None:
            opponent = "scripted" if self.team is Team.DEFENDER else "assign"
        self.arena = _arena(arena)
        self.render_mode = render_mode
        self.match = SteppedMatch(self.arena, engine=engine,
                                  max_steps=max_steps,
                                  opponent=_opponent(opponent, self.team.enemy),
                                  opponent_team=self.team.enemy)
        units = (self.arena.defenders.count if self.team is Team.DEFENDER
                 else self.arena.attackers.count)
        self.observation_space = spaces.Dict({
            "observation": spaces.Box(0.0, 1.0, (units, observation_size(self.arena, self.team)),
                                      np.float32),
            "action_mask": spaces.Box(0, 1, (units, n_actions(self.arena)), np.int8)})
        self.action_space = spaces.MultiDiscrete([n_actions(self.arena)] * units)

    def _observe(self) -> dict[str, np.ndarray]:
        vectors, masks = self.match.encoded(self.team)
        return {"observation": vectors, "action_mask": masks}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start a match; ``seed`` picks it as a tournament's seed does."""
        super().reset(seed=seed)
        match_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**63 - 1))
        self.match.reset(match_seed)
        return self._observe(), {}

    def step(self, action):
        """One move per unit (a ValueError if ``action`` is not one move index per unit)."""
        units = self.action_space.shape[0]
        action = checked_actions(self.arena, action, units, "action")
        reward = self.match.step({self.team: action})[self.team]
        terminated = self.match.over or (self.team is Team.ATTACKER
                                         and bool(self.match.attacker_done().all()))
        truncated = self.match.truncated and not terminated
        if self.render_mode == "human":
            self.render()
        return self._observe(), reward, terminated, truncated, _fault_info(self.match)


register_envs()
