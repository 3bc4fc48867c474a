"""The defaults and choices the command line's options show, in a module that imports nothing:
``tournament --help`` reads them without loading numpy or scipy. The modules that use them
import them from here, or (seats, engine) hold the same values, which a test keeps alike."""

from __future__ import annotations

CAPTURE_RULES = ("sector", "adjacent")
"""The values of the ``capture`` rule (``tournament.game.arena.CAPTURE_RULES``)."""

ISOLATIONS = ("auto", "none", "process", "sandbox")
"""Where strategies play: ``none`` in the engine's process; ``process`` each in a child of
the sandbox's template (``tournament.play.sandbox``), with whatever protections the machine
gives; ``sandbox`` the same, refusing to play without bubblewrap; ``auto`` built-in strategies
in the engine's process, every other one as under ``process``."""

DEFAULT_MEMORY_LIMIT = 2048
"""MiB an isolated strategy may allocate (``tournament.play.seats.DEFAULT_MEMORY_LIMIT``)."""

DEFAULT_TIME_LIMIT = 10.0
"""Seconds a strategy's step may take (the public ``tournament.DEFAULT_TIME_LIMIT``)."""

FAULTS = ("illegal_move", "strategy_error", "timeout", "crash")
"""The statuses of a match a strategy's fault ended (scored by the forfeit rule, reused)."""
MATCH_STATUSES = ("normal", *FAULTS, "error", "worker_crash", "worker_timeout")
"""A stored match's status: how it was played (``tournament.game.record.STATUSES``), or how
the tool failed to play it (``tournament.runs.store.NOT_REUSED``: an error, played again)."""


def status_kind(status: str) -> str:
    """``normal``, ``fault`` (a strategy's) or ``error`` (the tool's) for a match's status."""
    return "normal" if status == "normal" else "fault" if status in FAULTS else "error"

TEAMS = ("defender", "attacker")
"""The values of ``tournament.play.strategy.Team``, in its order."""

LEAGUE_TARGETS = ("nash", "top", "order", "alpharank")
"""What a league can settle (``tournament.runs.league.TARGETS``)."""

DEFAULT_DEFENDERS = ("stay", "greedy", "assign", "lp-defense")
"""The default tournament's defenders (``tournament.runs.config``)."""
DEFAULT_ATTACKERS = ("scripted", "drone", "random-walk", "lp-attack")
"""The default tournament's attackers."""
DEFAULT_ARENAS = ("small", "thesis-300", "walls-300")
"""The default tournament's arenas."""
DEFAULT_SEEDS = 20
"""Seeds per pairing in the default tournament."""

DEFAULT_DB = "tournament.sqlite"
"""The results database a command reads and writes unless ``--db`` (or ``$TOURNAMENT_DB``)
names another."""

MATCH_BUDGET = 120.0
"""Seconds a strategy may think over one whole match (``tournament.play.seats``)."""
