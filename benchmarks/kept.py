"""Where benchmarks keep what they make once (a large database, a round robin)."""

from __future__ import annotations

from pathlib import Path

import pytest


def kept_folder(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory,
                name: str) -> Path:
    """Pytest's cache folder ``name``, kept between runs, or a folder of this run's where
    there is no cache (``tournament bench`` runs pytest without it)."""
    cache = getattr(request.config, "cache", None)
    return Path(cache.mkdir(name)) if cache else tmp_path_factory.mktemp(name)
