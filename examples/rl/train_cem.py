"""Train a linear attacker policy by the cross-entropy method, numpy only, and save it.

    pip install -e '.[rl]'
    python examples/rl/train_cem.py --out attacker.npz
    tournament run examples/rl/cup.toml --db rl.sqlite

Each candidate's weights are scored by its mean return (infiltrations minus interceptions per
match) on the Gymnasium team environment (``tournament/RoboFlagTeam-v0``) against the shipped
defenders, every candidate of an iteration on the same matches; the mean of the best is kept.
The tournament then plays the saved policy, through the ``policy`` strategy, beside the
``stay`` and ``random-walk`` attackers.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from tournament.rl import RoboFlagTeamEnv

sys.path.insert(0, str(Path(__file__).parent))
from linear_policy import N_FEATURES, linear


def episode_return(env: RoboFlagTeamEnv, weights: np.ndarray, seed: int) -> float:
    """Infiltrations minus interceptions of one match."""
    act = linear({"weights": weights})
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(act(obs["observation"],
                                                             obs["action_mask"]))
        total += reward
        done = terminated or truncated
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arena", default="small")
    parser.add_argument("--opponents", nargs="+", default=["stay", "greedy", "assign"])
    parser.add_argument("--iterations", type=int, default=15)
    parser.add_argument("--population", type=int, default=24)
    parser.add_argument("--elite", type=int, default=6)
    parser.add_argument("--seeds", type=int, default=6, help="matches per candidate and opponent")
    parser.add_argument("--out", type=Path, default=Path("attacker.npz"))
    args = parser.parse_args()
    envs = [RoboFlagTeamEnv(args.arena, "attacker", opponent=o) for o in args.opponents]
    rng = np.random.default_rng(0)
    mean, std = np.zeros(N_FEATURES), np.full(N_FEATURES, 2.0)
    t0 = time.perf_counter()
    for it in range(args.iterations):
        seeds = rng.integers(0, 2**31, size=args.seeds)  # the same matches for every candidate
        candidates = mean + std * rng.standard_normal((args.population, N_FEATURES))
        fitness = np.array([np.mean([episode_return(env, w, int(s)) for env in envs
                                     for s in seeds]) for w in candidates])
        elite = candidates[np.argsort(-fitness)[: args.elite]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.1
        print(f"iteration {it + 1}: best {fitness.max():+.2f}, mean {fitness.mean():+.2f} "
              f"({time.perf_counter() - t0:.0f} s)", flush=True)
    np.savez(args.out, weights=mean)
    print(f"saved {args.out}: weights {np.round(mean, 2).tolist()}")


if __name__ == "__main__":
    main()
