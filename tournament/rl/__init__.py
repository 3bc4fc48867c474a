"""Learning agents: the game as PettingZoo and Gymnasium environments, and the one encoding
of observations and actions they and the ``policy`` strategy share (a public module).

The environments need the ``rl`` extra (``pip install 'roboflag-tournament[rl]'``); the
encoding needs only numpy. Importing this module registers ``tournament/RoboFlagTeam-v0``
with Gymnasium where Gymnasium is installed, so ``gymnasium.make`` finds it. Names are loaded
on first use (PEP 562).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

EXTRA_HINT = "pip install 'roboflag-tournament[rl]'"
"""How to install what the environments need."""

TEAM_ENV_ID = "tournament/RoboFlagTeam-v0"
"""The Gymnasium id of ``RoboFlagTeamEnv``."""

_FACE: dict[str, str] = {
    "RoboFlagParallelEnv": "tournament.rl.env",
    "RoboFlagTeamEnv": "tournament.rl.env",
    "ACTION_FEATURES": "tournament.play.encoding",
    "NEAR": "tournament.play.encoding",
    "action_features": "tournament.play.encoding",
    "action_masks": "tournament.play.encoding",
    "destinations": "tournament.play.encoding",
    "encode": "tournament.play.encoding",
    "moves": "tournament.play.encoding",
    "n_actions": "tournament.play.encoding",
    "observation_size": "tournament.play.encoding",
}
"""Public name -> the module that holds it."""

__all__ = [
    "ACTION_FEATURES",
    "EXTRA_HINT",
    "NEAR",
    "TEAM_ENV_ID",
    "RoboFlagParallelEnv",
    "RoboFlagTeamEnv",
    "action_features",
    "action_masks",
    "destinations",
    "encode",
    "moves",
    "n_actions",
    "observation_size",
    "register_envs",
]


def register_envs() -> None:
    """Register the Gymnasium environments (``tournament/RoboFlagTeam-v0``); needs Gymnasium.

    Also the target of the ``gymnasium.envs`` entry point, for Gymnasium versions that load
    plugins by it."""
    import gymnasium

    if TEAM_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=TEAM_ENV_ID, entry_point="tournament.rl.env:RoboFlagTeamEnv")


def __getattr__(name: str) -> Any:
    """Load a public name from its module on first use."""
    if name not in _FACE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_FACE[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The public names, loaded or not."""
    return sorted({*globals(), *__all__})


try:
    import gymnasium as _gymnasium  # noqa: F401  (registered only where it is installed)
except ImportError:
    pass
else:
    register_envs()

if TYPE_CHECKING:
    from tournament.play.encoding import (
        ACTION_FEATURES,
        NEAR,
        action_features,
        action_masks,
        destinations,
        encode,
        moves,
        n_actions,
        observation_size,
    )
    from tournament.rl.env import RoboFlagParallelEnv, RoboFlagTeamEnv
