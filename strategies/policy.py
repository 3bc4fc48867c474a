"""Any policy as a strategy: a learned agent enters a tournament like any other."""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from tournament import Observation, Strategy, Team
from tournament.game.moves import resolve_clashes
from tournament.play.encoding import destinations, encode, unit_masks

Policy = Callable[[np.ndarray, np.ndarray], Any]
"""``policy(observations, masks) -> actions``: one observation vector and action mask per
unit (``tournament.play.encoding``), one action per unit back."""


def _module(name: str) -> Any:
    """An importable module, or a ``.py`` file loaded by its path."""
    if not name.endswith(".py"):
        return importlib.import_module(name)
    path = Path(name)
    if not path.is_file():
        raise ValueError(f"policy: {name} is not a file")
    spec = importlib.util.spec_from_file_location(f"policy_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise ValueError(f"policy: {name} cannot be loaded as a module")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def load_policy(target: str, params: str = "") -> Policy:
    """The policy ``module:attribute`` (or ``path/to/file.py:attribute``); with ``params`` (an
    ``.npz`` file), the attribute is a factory called with the loaded arrays that returns the
    policy."""
    module, _, attribute = target.rpartition(":")
    if not module or not attribute:
        raise ValueError(f"policy must be module:attribute, not {target!r}")
    obj = getattr(_module(module), attribute)
    if params:
        path = Path(params)
        if not path.is_file():
            raise ValueError(f"params: {params} is not a file")
        with np.load(path, allow_pickle=False) as saved:
            obj = obj({k: saved[k] for k in saved.files})
    if not callable(obj):
        raise ValueError(f"policy {target!r} is not callable")
    return obj


class PolicyStrategy(Strategy):
    """Plays a learned policy over the environments' observation encoding.

    A policy trained in ``RoboFlagParallelEnv`` or ``RoboFlagTeamEnv`` plays the same game
    here (the encoding: ``tournament.play.encoding``).

    Not from the thesis: the entry point for learned agents. The policy runs user code, so
    under ``isolation = auto`` it plays in a process of its own, with the time limit of any
    strategy.

    Parameters:
        policy: ``module:attribute`` (or ``file.py:attribute``) of the policy,
            ``policy(observations, masks) -> actions``, or of a factory of one when
            ``params`` is given.
        params: an ``.npz`` file of the policy's parameters, passed to the factory.
    """

    name = "policy"
    teams = (Team.DEFENDER, Team.ATTACKER)
    runs_user_code: ClassVar[bool] = True

    def __init__(self, policy: str = "", params: str = "") -> None:
        if not policy:
            raise ValueError("policy: give module:attribute of the policy")
        self._act = load_policy(policy, params)

    def step(self, obs: Observation) -> np.ndarray:
        """The policy's action for each unit, as destinations: an illegal action stays, and of
        units sent into one sector the one there, else the lowest-numbered, gets it."""
        vectors = encode(self.arena, obs, self.arena.max_steps)
        masks = unit_masks(self.arena, self.team, obs.own, obs.own_active)
        actions = np.asarray(self._act(vectors, masks), dtype=np.int64).reshape(-1)
        if actions.shape != (len(obs.own),):
            raise ValueError(f"the policy gave {actions.shape[0]} actions for {len(obs.own)} "
                             "units")
        wanted = destinations(self.arena, self.team, obs.own, actions)
        return resolve_clashes(obs.own, wanted, obs.own_active)  # as the environments do
