"""The egomotion figures (thesis 3.2–3.6, 3.8–3.11) draw on plain Figures, without pyplot."""

from __future__ import annotations

import io

import matplotlib
import numpy as np
from PIL import Image

from cinav.viz import png_bytes
from cinav.viz.egomotion import (
    cloud_figure,
    codebook_figure,
    error_figure,
    overlap_figure,
    path_figure,
    sensor_images_figure,
)


def _decodes(fig) -> tuple[int, int]:
    with Image.open(io.BytesIO(png_bytes(fig))) as im:
        return im.size


def test_every_figure_renders_and_leaves_the_backend_alone():
    backend = matplotlib.get_backend()
    rng = np.random.default_rng(0)
    cloud = rng.normal([0, 0, 3000], [800, 500, 300], size=(500, 3))
    amp = rng.integers(0, 60000, (144, 176)).astype(np.uint16)
    dist = rng.integers(0, 7500, (144, 176)).astype(np.uint16)
    path = np.column_stack([np.arange(10) * 100.0, np.zeros(10), np.zeros(10)])
    figs = [
        sensor_images_figure(amp, dist, title="t"),
        cloud_figure([("before", cloud), ("after", cloud[:200])]),
        codebook_figure(cloud, cloud[:400], (20, 20), cloud[:200]),
        path_figure([("p", {"true": path, "ES": path + 5})]),
        error_figure("e", {"ES": np.linspace(0, 1, 10)}),
        overlap_figure({"every 1": (rng.uniform(0, 1, 20), rng.uniform(0, 200, 20), np.ones(20))}),
    ]
    for fig in figs:
        w, h = _decodes(fig)
        assert w > 200 and h > 200
    assert matplotlib.get_backend() == backend
    assert len(figs[2].axes) == 2 and len(figs[1].axes) == 2
