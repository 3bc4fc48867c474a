"""A results database of the README's 100,000-match run (``greedy`` and ``assign`` against
``scripted`` and ``drone`` on ``small``, 25,000 seeds), made in about a minute instead of five:
a few seeds of each pairing are played for real, and their rows are stored again, through
``Store.add_match`` one match a transaction as a run stores them, under every seed index of
the run. The rows have the shapes of real ones (records, outcomes, per-step planning times);
only their variety is smaller. The run keeps the stamp of the code that played them, as a
run made by ``tournament run`` does."""

from __future__ import annotations

import itertools
from pathlib import Path

from tournament.play.loop import versions
from tournament.runs.config import TournamentConfig
from tournament.runs.runner import derive_seed, match_keys, run_tournament, stamp_of
from tournament.runs.store import Store

CONFIG = TournamentConfig(defenders=("greedy", "assign"), attackers=("scripted", "drone"),
                          arenas=("small",), seeds=25_000, name="large")
"""The README's large run: 4 pairings x 25,000 seeds."""

PLAYED_SEEDS = 40
"""Seeds of each pairing played for real; the rest repeat them in turn."""


def build(path: Path, config: TournamentConfig = CONFIG, jobs: int = 2) -> Path:
    """Make the database at ``path`` (kept if it is there already, finished)."""
    if path.exists():
        with Store(path, readonly=True) as store:
            run = store.find_run(config.run_name)
            if run is not None and run.stored == config.total:
                return path
        path.unlink()
    sample = TournamentConfig(defenders=config.defenders, attackers=config.attackers,
                              arenas=config.arenas, seeds=PLAYED_SEEDS, name="sample")
    scratch = path.with_name(path.name + ".sample")
    scratch.unlink(missing_ok=True)
    with Store(scratch) as store:
        run_tournament(store, sample, jobs=jobs)
        played: dict[tuple[str, str, str], list[dict]] = {}
        for row in store.matches(store.run("sample").id, records=True):
            played.setdefault((row["arena"], row["defender"], row["attacker"]), []).append(row)
    scratch.unlink()
    with Store(path) as store:
        run = store.create_run(config.run_name, config.to_dict(), versions(), config.total)
        cycles = {pairing: itertools.cycle(rows) for pairing, rows in played.items()}
        for arena, defender, attacker, index in match_keys(config):
            row = dict(next(cycles[arena, defender, attacker]))
            row["seed_index"] = index
            row["seed"] = derive_seed(config.seed, arena, defender, attacker, index,
                                      config.pairing)
            store.add_match(run.id, row)
        store.finish_run(run.id)
        if stamp := stamp_of(config):  # as a run made by `tournament run` is
            store.keep_stamp(run.id, stamp)
    return path


if __name__ == "__main__":
    import sys

    print(build(Path(sys.argv[1])))
