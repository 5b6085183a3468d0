"""Appearance baselines and their map/query protocol (realism check of the walks)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from cinav import InputError
from cinav.places.baselines import (
    dct_features,
    landmarks_along,
    nearest_landmark,
    prepare_frames,
    run_baselines,
)


def test_dct_of_a_constant_image_is_its_dc_term():
    F = np.full((1, 20, 30), 7.0)
    d = dct_features(F, size=10)
    assert d.shape == (1, 100)
    np.testing.assert_allclose(d[0, 0], 7.0 * np.sqrt(20 * 30))
    np.testing.assert_allclose(d[0, 1:], 0.0, atol=1e-12)
    with pytest.raises(InputError, match=r"\(1, 5, 30\)"):
        dct_features(np.zeros((1, 5, 30)))


def test_landmarks_along_a_straight_path():
    P = np.column_stack([np.linspace(0, 10, 101), np.zeros(101)])  # 0.1 apart
    idx = landmarks_along(P, 2.5)
    np.testing.assert_array_equal(idx, [0, 25, 50, 75, 100])
    gt = nearest_landmark(P, P[idx])
    assert gt[0] == 0 and gt[12] == 0 and gt[13] == 1 and gt[-1] == 4


def test_prepare_frames_resizes_and_greys():
    rgb = np.zeros((40, 80, 3), np.uint8)
    rgb[..., 0] = 90
    out = prepare_frames([rgb, np.full((20, 30), 200, np.uint8)], size=(16, 8))
    assert out.shape == (2, 8, 16)
    np.testing.assert_allclose(out[0], 30.0)
    np.testing.assert_allclose(out[1], 200.0)


def test_baselines_recognise_noisy_copies_and_not_noise():
    rng = np.random.default_rng(0)
    places = rng.uniform(0, 255, size=(20, 61, 157))
    labels = np.repeat(np.arange(20), 5)
    mapf = places[labels] + rng.normal(0, 5, size=(100, 61, 157))
    copies = places[labels] + rng.normal(0, 5, size=(100, 61, 157))
    noise = rng.uniform(0, 255, size=(100, 61, 157))
    r = run_baselines(mapf, labels, {"copies": (copies, labels), "noise": (noise, labels)})
    for b in r.names:
        assert r.rates[b]["copies"] == 1.0
        assert r.rates[b]["noise"] < 0.2
    with pytest.raises(InputError, match="100 map frames but 3"):
        run_baselines(mapf, [0, 1, 2], {})


def test_gardens_point_reference(gardens_point):
    # the real traversals the simulated walks are compared with: day→day is hard but far
    # above chance (1/20), day→night is near chance for these simple baselines
    def load(name):
        files = sorted((gardens_point / name).glob("*.jpg"))
        return prepare_frames(Image.open(f).convert("L") for f in files)

    labels = np.arange(200) // 10
    mapf = load("day_left")
    r = run_baselines(
        mapf, labels, {"day": (load("day_right"), labels), "night": (load("night_right"), labels)}
    )
    for b in r.names:
        assert 0.3 < r.rates[b]["day"] < 0.8, r.rates
        assert r.rates[b]["night"] < 0.15, r.rates
