"""``tournament predict``: one enemy prediction, summarised and drawn."""

from __future__ import annotations

import argparse
import sys

from tournament.choices import TEAMS
from tournament.cli.common import bounded_int, json_text
from tournament.errors import SpecError
from tournament.game.team import Team
from tournament.limits import MAX_PREDICTION_VALUES

TYPE_CHECKING = False  # typing.TYPE_CHECKING without loading typing: start-up stays fast
if TYPE_CHECKING:
    from typing import Any

    import numpy as np
    from rich.console import Console

# The handlers import the rest themselves: that keeps the command's start-up fast.

FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
"""What ``--out`` may name: the formats the heat map is drawn in."""


def register(sub: Any) -> None:
    """Add the commands of this module to the subcommand parser."""
    predict = sub.add_parser(
        "predict", help="predict enemy occupancy and draw it",
        description="Predict where enemy units will be over the horizon and draw a heat map. "
                    "The predictor runs in this process, unsandboxed (as `python -c` would run "
                    "it): use it on a plugin's predictor only if you trust its code.",
    )
    predict.add_argument("arena", help="arena name or path to an arena .toml")
    predict.add_argument("predictor", help="predictor spec NAME[:key=value,...]")
    predict.add_argument("--positions", required=True,
                         help="enemy sectors now: ids or row:col, comma-separated")
    predict.add_argument("--prev", help="enemy sectors one step earlier (velocity predictors)")
    predict.add_argument("--own", help="the predicting team's sectors (g-attack)")
    predict.add_argument("--team", choices=TEAMS,
                         help="the team predicted (default: the predictor's first)")
    predict.add_argument("--horizon", type=bounded_int(1, 500), default=6,
                         help="stages to predict, N_p (default 6)")
    predict.add_argument("--out", help="write the heat map to this file (.png, .svg or .pdf)")
    predict.add_argument("--json", action="store_true", help="print the summary as JSON")
    predict.set_defaults(run=cmd_predict)


def parse_sectors(text: str | None, arena: Any, option: str) -> np.ndarray | None:
    """Sectors from ``3,17,4:5`` (ids or row:col), checked against the arena."""
    import numpy as np

    if text is None:
        return None
    out = []
    for token in (t.strip() for t in text.split(",")):
        if not token:
            continue
        try:
            if ":" in token:
                row, col = (int(v) for v in token.split(":"))
                if not (0 <= row < arena.height and 0 <= col < arena.width):
                    raise SpecError(f"{option}: {token} is off the {arena.width} x "
                                    f"{arena.height} grid of {arena.name!r}")
                out.append(row * arena.width + col)
            else:
                out.append(int(token))
        except ValueError:
            raise SpecError(f"{option}: {token!r} is not a sector id or row:col") from None
        if not 0 <= out[-1] < arena.n_sectors:
            raise SpecError(f"{option}: sector {out[-1]} is off the grid of {arena.name!r}")
        if arena.obstacle_mask[out[-1]]:
            raise SpecError(f"{option}: sector {token} is an obstacle")
    return np.array(out, dtype=np.int64)


def cmd_predict(args: argparse.Namespace, console: Console) -> int:
    """``tournament predict``: one prediction, summarised and drawn."""
    # here, not at the top: --help stays fast
    from tournament.files import output_file
    from tournament.output.plots import prediction_figure
    from tournament.planning.predictor import Situation
    from tournament.plugins.manager import arena_registry, predictor_registry

    if args.out:
        output_file(args.out, "--out", FIGURE_SUFFIXES)
    arena = arena_registry().resolve(args.arena)
    predictor = predictor_registry().create(args.predictor)
    positions, prev, own = _situation_sectors(args, arena)
    team = Team(args.team) if args.team else predictor.teams[0]
    situation = Situation(positions, team, enemy_prev=prev, own=own)
    prediction = predictor.predict(arena, situation, args.horizon)
    stats = _statistics(arena, prediction)
    path = None
    if args.out:  # a figure only where one is asked for
        path = prediction_figure(arena, prediction, positions, args.out,
                                 title=f"{predictor.label} on {arena.name}: {team.value}s")
    if args.json:
        summary = {"arena": arena.name, "predictor": predictor.label, "team": team.value,
                   "horizon": args.horizon, "positions": positions.tolist(),
                   **{key: value.tolist() for key, value in stats.items()},
                   "figure": None if path is None else str(path)}
        sys.stdout.write(json_text(summary) + "\n")
        return 0
    console.print(_summary_table(arena, f"{predictor.label} on {arena.name}: "
                                        f"{len(positions)} {team.value}s", stats))
    if path is not None:
        console.print(f"heat map: {path}")
    return 0


def _situation_sectors(args: argparse.Namespace, arena: Any
                       ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """The enemy's sectors now and one step earlier, and the predicting team's, checked
    against each other and against the size a prediction may have."""
    positions = parse_sectors(args.positions, arena, "--positions")
    prev = parse_sectors(args.prev, arena, "--prev")
    own = parse_sectors(args.own, arena, "--own")
    if positions is None or len(positions) == 0:
        raise SpecError("--positions: give at least one sector")
    if prev is not None and len(prev) != len(positions):
        raise SpecError(f"--prev: {len(prev)} sectors for {len(positions)} positions")
    values = args.horizon * len(positions) * arena.n_sectors
    if values > MAX_PREDICTION_VALUES:
        raise SpecError(f"--horizon {args.horizon}: {args.horizon} stages x {len(positions)} "
                        f"units x {arena.n_sectors} sectors is more than the "
                        f"{MAX_PREDICTION_VALUES:,} values a prediction may hold; give a shorter "
                        "horizon or fewer positions")
    return positions, prev, own


def _statistics(arena: Any, prediction: np.ndarray) -> dict[str, np.ndarray]:
    """Per stage and unit: the mass, the most probable sector and its probability, and the
    expected distance to the defense zone."""
    import numpy as np  # here, not at the top: --help stays fast

    best = prediction.argmax(axis=2)
    dist = np.where(np.isfinite(arena.dist_to_dz), arena.dist_to_dz, 0.0)
    return {"mass": prediction.sum(axis=2), "most_probable": best,
            "most_probable_p": np.take_along_axis(prediction, best[:, :, None], axis=2)[:, :, 0],
            "expected_dz_distance": (prediction * dist).sum(axis=2)}


def _summary_table(arena: Any, title: str, stats: dict[str, np.ndarray]) -> Any:
    """The statistics as a table: a row per stage, a column per unit."""
    from rich.table import Table  # here, not at the top: --help stays fast

    best, best_p = stats["most_probable"], stats["most_probable_p"]
    expected, mass = stats["expected_dz_distance"], stats["mass"]
    table = Table(title=title)
    table.add_column("stage", justify="right")
    for j in range(best.shape[1]):
        table.add_column(f"unit {j}: most probable (p), distance to DZ", overflow="fold")
    table.add_column("total mass", justify="right")
    for t in range(best.shape[0]):
        cells = []
        for j in range(best.shape[1]):
            r, c = arena.coords(int(best[t, j]))
            cells.append(f"{best[t, j]} [{r}, {c}] ({best_p[t, j]:.2f}), {expected[t, j]:.2f}")
        table.add_row(str(t + 1), *cells, f"{mass[t].sum():.6f}")
    return table
