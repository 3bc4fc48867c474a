"""Benchmarks run on built-in plugins only, like the tests."""

from __future__ import annotations

import os

os.environ["TOURNAMENT_DISABLE_PLUGIN_AUTOLOAD"] = "1"
