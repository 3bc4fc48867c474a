"""The hook implementations the tournament loads through the ``tournament`` entry point."""

from __future__ import annotations

from roboflag_example.zone_guard import ZoneGuard
from tournament import hookimpl


@hookimpl
def register_strategies(register):
    """Register the zone-guard defender."""
    register(ZoneGuard)
