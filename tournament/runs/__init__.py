"""Runs: tournament files, the runner, the results store, summaries, leagues."""
