"""The built-in arenas: every ``*.toml`` file in this package, registered by its file name."""

from __future__ import annotations

from collections.abc import Callable
from importlib.resources import files

from tournament import hookimpl


@hookimpl
def register_arenas(register: Callable[..., None]) -> None:
    """Register each shipped arena file under its stem."""
    for item in sorted(files(__name__).iterdir(), key=lambda p: p.name):
        if item.name.endswith(".toml"):
            register(item, name=item.name.removesuffix(".toml"))
