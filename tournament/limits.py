"""Bounds on the numbers a user gives: past them a value is surely a mistake, and taking it
would cost unbounded time or memory before anything is said."""

from __future__ import annotations

MAX_TIME_LIMIT = 3600.0
"""Seconds a strategy's step may be allowed (``time_limit``, ``--time-limit``)."""

MAX_SEEDS = 100_000
"""Seeds per pairing and arena in one tournament."""

MAX_MATCHES = 1_000_000
"""Matches in one tournament."""

MAX_SEED = 2**63 - 1
"""Largest seed (a match's or a tournament's): it is stored as a 64-bit integer."""

MAX_STEPS = 100_000
"""Largest ``max_steps`` of a match."""

MAX_HORIZON = 500
"""Largest planning horizon of an LP planner; on an arena also at most its ``max_steps``."""

MAX_PREDICTION_VALUES = 50_000_000
"""Largest prediction ``tournament predict`` computes (stages x units x sectors: 400 MB)."""

MAX_SUBSTEPS = 1000
"""Integration substeps a period of the Cornell engine (default 10; 100,000 took 65 s for one
match on the 9 x 9 arena)."""

MAX_MATCH_BUDGET = 86400.0
"""Largest thinking budget (seconds) a strategy may be given for one match."""
