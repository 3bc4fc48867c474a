"""Figures: the colours of heat-map labels."""

from __future__ import annotations

import matplotlib

from tournament.output.plots import label_colour, luminance


def test_heat_map_labels_contrast_with_their_cell():
    viridis, magma = matplotlib.colormaps["viridis"], matplotlib.colormaps["magma_r"]
    assert label_colour(viridis(1.0)) == "black"  # bright yellow: black numbers
    assert label_colour(viridis(0.0)) == "white"  # dark purple: white ones
    assert label_colour(magma(0.0)) == "black" and label_colour(magma(1.0)) == "white"
    assert luminance((1.0, 1.0, 1.0)) == 1.0 and luminance((0.0, 0.0, 0.0)) == 0.0
