"""Figures: the colours of heat-map labels, and a replay's animation."""

from __future__ import annotations

import matplotlib

from tournament.output.plots import label_colour, luminance, replay_gif


def test_heat_map_labels_contrast_with_their_cell():
    viridis, magma = matplotlib.colormaps["viridis"], matplotlib.colormaps["magma_r"]
    assert label_colour(viridis(1.0)) == "black"  # bright yellow: black numbers
    assert label_colour(viridis(0.0)) == "white"  # dark purple: white ones
    assert label_colour(magma(0.0)) == "black" and label_colour(magma(1.0)) == "white"
    assert luminance((1.0, 1.0, 1.0)) == 1.0 and luminance((0.0, 0.0, 0.0)) == 0.0


def test_a_replay_gif_draws_each_step_once_and_counts_it_once(tmp_path):
    from PIL import Image

    from tournament.play.simple import play_match
    from tournament.plugins.manager import arena_registry, strategy_registry

    arena, registry = arena_registry().get("small"), strategy_registry()
    record = play_match(arena, registry.create("greedy"), registry.create("drone"), 0).to_dict()
    told: list[tuple[int, int]] = []
    path = replay_gif(arena, record, tmp_path / "m.gif", on_frame=lambda t, n: told.append((t, n)))
    steps = len(record["defender_positions"])
    assert told == [(t, steps) for t in range(steps)]
    assert Image.open(path).n_frames == steps
