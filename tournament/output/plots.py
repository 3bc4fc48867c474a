"""Figures with matplotlib (Agg backend): predictions, match paths, report charts."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from tournament.game.arena import Arena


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
    return _save(fig, out)


def draw_paths(ax, arena: Arena, record: dict, *, title: str | None = None) -> None:
    """One match on the arena, in the style of the thesis's Figures 5.2-5.7: zones, each
    unit's path (defenders blue, attackers red), starts (circles), interceptions (black x)
    and infiltrations (gold stars)."""
    ax.set_xlim(-0.5, arena.width - 0.5)
    ax.set_ylim(arena.height - 0.5, -0.5)
    ax.set_aspect("equal")
    lz = np.zeros((arena.height, arena.width, 4))
    r, c = arena.coords(np.array(arena.low_energy_zone, dtype=np.int64))
    lz[r, c] = (1.0, 0.85, 0.4, 0.35)
    r, c = arena.coords(np.array(arena.defense_zone, dtype=np.int64))
    lz[r, c] = (0.9, 0.2, 0.2, 0.35)
    ax.imshow(lz, interpolation="nearest")
    draw_zones(ax, arena)
    for key, colour in (("defender_positions", "tab:blue"), ("attacker_positions", "tab:red")):
        positions = np.array(record[key], dtype=np.int64)
        rows, cols = arena.coords(positions)
        for unit in range(positions.shape[1]):
            ax.plot(cols[:, unit], rows[:, unit], "-", color=colour, lw=1.6, alpha=0.9)
            ax.plot(cols[0, unit], rows[0, unit], "o", color=colour, ms=5)
    for event in record["events"]:
        r, c = arena.coords(event["sector"])
        if event["kind"] == "interception":
            ax.plot(c, r, "x", color="black", ms=9, mew=2.2)
        else:
            ax.plot(c, r, "*", color="gold", ms=13, mec="black", mew=0.8)
    ax.set_xticks(range(0, arena.width, 5))
    ax.set_yticks(range(0, arena.height, 5))
    ax.tick_params(labelsize=7)
    if title:
        ax.set_title(title, fontsize=8)


def path_figure(arena: Arena, records: list[tuple[str, dict]], out: str | Path,
                columns: int = 3) -> Path:
    """Path plots of several matches side by side."""
    plt = _pyplot()
    rows = max(1, -(-len(records) // columns))
    cols = min(columns, max(1, len(records)))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False,
                             constrained_layout=True)
    for ax in axes.ravel()[len(records):]:
        ax.axis("off")
    for ax, (title, record) in zip(axes.ravel(), records, strict=False):
        draw_paths(ax, arena, record, title=title)
    return _save(fig, out)


def _save(fig, out: str | Path) -> Path:
    plt = _pyplot()
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def luminance(rgba: np.ndarray) -> float:
    """Relative luminance (WCAG) of an sRGB colour with components in [0, 1]."""
    c = np.asarray(rgba, dtype=float)[:3]
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return float(linear @ np.array([0.2126, 0.7152, 0.0722]))


def label_colour(rgba: np.ndarray) -> str:
    """Black or white, whichever contrasts more with a cell of colour ``rgba``."""
    # Contrast with black is (L + 0.05) / 0.05, with white 1.05 / (L + 0.05): equal at 0.179.
    return "black" if luminance(rgba) > 0.179 else "white"


def heatmap_figure(defenders: list[str], attackers: list[str], values: dict[str, np.ndarray],
                   out: str | Path) -> Path:
    """Side-by-side heat maps (one per entry of ``values``) of defender x attacker means."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(values), figsize=(1.2 + 1.3 * len(attackers) * len(values)
                                                      + 1.5, 1.0 + 0.55 * len(defenders)),
                             squeeze=False, constrained_layout=True)
    for ax, (label, grid) in zip(axes[0], values.items(), strict=True):
        image = ax.imshow(grid, cmap="magma_r" if "infil" in label else "viridis",
                          aspect="auto")
        ax.set_xticks(range(len(attackers)), attackers, rotation=30, ha="right", fontsize=7)
        ax.set_yticks(range(len(defenders)), defenders, fontsize=7)
        colours = image.cmap(image.norm(np.nan_to_num(grid)))
        for i in range(grid.shape[0]):
            for j in range(grid.shape[1]):
                if np.isnan(grid[i, j]):
                    continue
                ax.text(j, i, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=7,
                        color=label_colour(colours[i, j]))
        ax.set_title(label, fontsize=9)
        fig.colorbar(image, ax=ax, shrink=0.8)
    return _save(fig, out)


def box_figure(groups: dict[str, dict[str, list[float]]], out: str | Path, *,
               log: bool = False, ylabel: str = "") -> Path:
    """Box plots, one panel per entry of ``groups`` (panel -> label -> values)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(groups), figsize=(5.2 * len(groups), 3.6), squeeze=False,
                             constrained_layout=True)
    for ax, (title, data) in zip(axes[0], groups.items(), strict=True):
        labels = list(data)
        ax.boxplot([data[k] if len(data[k]) else [np.nan] for k in labels], showfliers=not log)
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=30, ha="right", fontsize=7)
        if log:
            ax.set_yscale("log")
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(alpha=0.3)
    return _save(fig, out)


def stacked_bars(labels: list[str], parts: dict[str, list[float]], out: str | Path, *,
                 ylabel: str) -> Path:
    """Stacked bars (e.g. build vs solve time per LP variant)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(1.5 + 1.1 * len(labels), 3.4), constrained_layout=True)
    bottom = np.zeros(len(labels))
    for name, values in parts.items():
        ax.bar(range(len(labels)), values, bottom=bottom, label=name)
        bottom += np.asarray(values)
    ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel(ylabel, fontsize=8)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3, axis="y")
    return _save(fig, out)


def replay_gif(arena: Arena, record: dict, out: str | Path, *, fps: float = 4.0,
               on_frame: Callable[[int, int], None] | None = None) -> Path:
    """An animation of a match, one frame per step (GIF, via Pillow); ``on_frame(t, total)``
    is told of each frame drawn."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    fig, ax = plt.subplots(figsize=(5.2, 4.2), constrained_layout=True)
    steps = len(record["defender_positions"])

    def frame(t: int):
        ax.clear()
        partial = dict(record)
        partial["defender_positions"] = record["defender_positions"][: t + 1]
        partial["attacker_positions"] = record["attacker_positions"][: t + 1]
        partial["events"] = [e for e in record["events"] if e["step"] <= t]
        draw_paths(ax, arena, partial, title=f"{record['arena']}: {record['defender']} vs "
                                             f"{record['attacker']}, step {t} of {steps - 1}")
        if on_frame is not None:
            on_frame(t, steps)
        return []

    # an init_func of its own, or the animation draws (and counts) the first frame twice
    animation = FuncAnimation(fig, frame, frames=steps, init_func=list, blit=False)
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    animation.save(path, writer=PillowWriter(fps=fps))  # type: ignore[arg-type]  # floats work
    plt.close(fig)
    return path


def loglog_figure(series: dict[str, list[dict[str, float]]], out: str | Path, *, xlabel: str,
                  fits: dict[str, float]) -> Path:
    """Median seconds against x on log-log axes, one line per series, exponents in the legend."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 3.6), constrained_layout=True)
    for name, rows in series.items():
        x = [r["x"] for r in rows]
        y = [r["median_s"] for r in rows]
        ax.loglog(x, y, "o-", label=f"{name} (exponent {fits[name]:.2f})")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("seconds per planning step")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, out)
