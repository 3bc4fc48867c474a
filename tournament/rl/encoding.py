"""The environments' observation and action encoding, where their users look for it: its home
is ``tournament.play.encoding``, which the ``policy`` strategy imports without Gymnasium."""

from __future__ import annotations

from tournament.play.encoding import (
    ACTION_FEATURES,
    NEAR,
    action_features,
    action_masks,
    checked_actions,
    destinations,
    encode,
    moves,
    n_actions,
    observation_size,
    unit_masks,
)

__all__ = ["ACTION_FEATURES", "NEAR", "action_features", "action_masks", "checked_actions",
           "destinations", "encode", "moves", "n_actions", "observation_size", "unit_masks"]
