"""Figures with matplotlib (Agg backend): predicted enemy occupancy over the arena."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tournament.arena import Arena


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def zone_outline(arena: Arena, sectors: tuple[int, ...] | np.ndarray) -> list:
    """Line segments around a set of sectors (only edges between inside and outside)."""
    inside = np.zeros(arena.n_sectors, dtype=bool)
    inside[list(sectors)] = True
    grid = inside.reshape(arena.height, arena.width)
    padded = np.pad(grid, 1)
    segments = []
    rows, cols = np.nonzero(grid)
    for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
        pr, pc = r + 1, c + 1
        if not padded[pr - 1, pc]:
            segments.append([(c - 0.5, r - 0.5), (c + 0.5, r - 0.5)])
        if not padded[pr + 1, pc]:
            segments.append([(c - 0.5, r + 0.5), (c + 0.5, r + 0.5)])
        if not padded[pr, pc - 1]:
            segments.append([(c - 0.5, r - 0.5), (c - 0.5, r + 0.5)])
        if not padded[pr, pc + 1]:
            segments.append([(c + 0.5, r - 0.5), (c + 0.5, r + 0.5)])
    return segments


def draw_zones(ax, arena: Arena) -> None:
    """Outline the DZ (red) and the low-energy zone (dashed gold), grey the obstacles."""
    from matplotlib.collections import LineCollection

    ax.add_collection(LineCollection(zone_outline(arena, arena.low_energy_zone),
                                     colors="goldenrod", linestyles="--", linewidths=0.9))
    ax.add_collection(LineCollection(zone_outline(arena, arena.defense_zone), colors="red",
                                     linewidths=1.5))
    if arena.obstacles:
        grid = np.zeros((arena.height, arena.width, 4))
        r, c = arena.coords(np.array(arena.obstacles))
        grid[r, c] = (0.55, 0.55, 0.55, 1.0)
        ax.imshow(grid, interpolation="nearest")


def prediction_figure(
    arena: Arena,
    prediction: np.ndarray,
    start: np.ndarray,
    out: str | Path,
    *,
    title: str,
    max_panels: int = 6,
) -> Path:
    """Heat maps of the summed predicted occupancy at chosen stages, like Figures 4.6-4.8."""
    plt = _pyplot()
    from matplotlib.colors import PowerNorm

    horizon = prediction.shape[0]
    stages = np.unique(np.linspace(1, horizon, num=min(horizon, max_panels)).round().astype(int))
    total = prediction.sum(axis=1)
    vmax = max(float(total[stages - 1].max()), 1e-12)
    fig, axes = plt.subplots(1, len(stages), figsize=(3.2 * len(stages) + 0.8, 3.0),
                             squeeze=False, constrained_layout=True)
    image = None
    for ax, stage in zip(axes[0], stages, strict=True):
        grid = total[stage - 1].reshape(arena.height, arena.width)
        image = ax.imshow(grid, cmap="viridis", norm=PowerNorm(0.5, vmin=0.0, vmax=vmax),
                          interpolation="nearest")
        draw_zones(ax, arena)
        r, c = arena.coords(np.asarray(start))
        ax.scatter(c, r, marker="x", color="white", s=30, linewidths=1.2, label="now")
        ax.set_title(f"stage {stage}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    assert image is not None
    fig.colorbar(image, ax=axes[0].tolist(), shrink=0.85,
                 label="predicted occupancy (square-root scale)")
    fig.suptitle(title, fontsize=10)
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
