"""A run's summary as its store keeps it: ``run_summary`` answers from the kept one without
loading numpy (``show`` of a finished run starts and answers at once), and computes it
(``tournament.runs.summary``) only when the run's matches changed."""

from __future__ import annotations

from typing import Any

SUMMARY_VERSION = 6
"""Bumped whenever ``tournament.runs.summary.summary`` changes what it computes, so saved summaries
are not reused."""


def run_summary(store: Any, run_id: int) -> dict[str, Any]:
    """``summary`` of a stored run, read the light way (memory and time grow with the matches'
    scalar columns; per-step figures are read from at most ``PLANNING_SAMPLE`` matches), and
    kept in the store (``Store.save_summary``) for the next call until the run's matches
    change."""
    key = [*store.summary_key(run_id), SUMMARY_VERSION]
    saved = store.cached_summary(run_id, key)
    if saved is not None:
        return saved
    # summary imports this module (and numpy): read here, on a miss only
    from tournament.runs.summary import PLANNING_SAMPLE, summary

    data = summary(store.summary_table(run_id), store.planning_sample(run_id, PLANNING_SAMPLE))
    store.save_summary(run_id, key, data)
    return data
