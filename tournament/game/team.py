"""The two teams of a match: defenders and attackers."""

from __future__ import annotations

import enum


class Team(enum.StrEnum):
    """The two sides of a match."""

    DEFENDER = "defender"
    ATTACKER = "attacker"

    @property
    def enemy(self) -> Team:
        """The other team."""
        return Team.ATTACKER if self is Team.DEFENDER else Team.DEFENDER
