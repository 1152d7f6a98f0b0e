"""Checks that a written figure is a real plot: a PNG of the expected pixel size whose axes hold data."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def assert_plot(path: Path, min_width: int = 500, min_height: int = 300, min_coloured: float = 0.001) -> None:
    """Assert ``path`` is a PNG at least ``min_width`` x ``min_height`` pixels with plotted data in it.

    Axes, ticks and labels are drawn in black and grey; the data (paths, error curves, wheel speeds) in
    colour. A figure whose axes stayed empty has (almost) no coloured pixel: at least ``min_coloured`` of
    the pixels must be clearly coloured (channel spread above 0.25).
    """
    import matplotlib.image

    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    img = matplotlib.image.imread(path)
    height, width = img.shape[:2]
    assert width >= min_width and height >= min_height, f"{path.name}: {width} x {height} pixels"
    rgb = img[..., :3]
    coloured = float(np.mean((rgb.max(axis=2) - rgb.min(axis=2)) > 0.25))
    assert coloured >= min_coloured, f"{path.name}: only {100 * coloured:.3f} % coloured pixels (empty axes?)"
