"""Features offered to the chapter 2 methods: DCT, patch normalisation, HOG."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.fft import dctn

from cinav.errors import ConfigError
from cinav.places.features import (
    FEATURES,
    dct_features,
    downsample,
    get_feature,
    hog_features,
    patchnorm_features,
)

RNG = np.random.default_rng(0)
IMGS = RNG.uniform(20, 200, size=(3, 64, 128))


def test_dct_features_are_the_upper_left_of_scipy_dctn():
    ref = np.stack([dctn(f, norm="ortho")[:10, :10].ravel() for f in IMGS])
    assert np.allclose(dct_features(IMGS), ref)
    assert dct_features(IMGS).shape == (3, 100)


def test_downsample_box_average_is_exact_on_blocks():
    img = np.arange(16.0).reshape(1, 4, 4)
    out = downsample(img, (2, 2))
    assert np.allclose(out[0], [[2.5, 4.5], [10.5, 12.5]])


@settings(max_examples=25, deadline=None)
@given(a=st.floats(0.1, 5.0), b=st.floats(-100.0, 100.0))
def test_patchnorm_invariant_to_affine_brightness(a, b):
    assert np.allclose(patchnorm_features(IMGS), patchnorm_features(a * IMGS + b), atol=1e-5)


def test_patchnorm_patches_are_standardised():
    Z = patchnorm_features(IMGS, shape=(32, 64), patch=8).reshape(3, 4, 8, 8, 8)
    assert np.allclose(Z.mean(axis=(2, 4)), 0.0, atol=1e-9)
    assert np.allclose(Z.std(axis=(2, 4)), 1.0)
    flat = patchnorm_features(np.full((1, 64, 128), 7.0))
    assert np.all(flat == 0.0)


@settings(max_examples=25, deadline=None)
@given(a=st.floats(0.05, 20.0), b=st.floats(-50.0, 50.0))
def test_hog_invariant_to_brightness_scaling(a, b):
    assert np.allclose(hog_features(IMGS), hog_features(a * IMGS + b), atol=1e-6)


def test_hog_sees_orientation():
    x = np.arange(128.0)
    vertical_edges = np.tile(np.sin(x / 3.0), (64, 1))[None]
    horizontal_edges = np.transpose(np.tile(np.sin(np.arange(64.0) / 3.0), (128, 1)))[None]
    h1 = hog_features(vertical_edges, block=1).reshape(-1, 9).sum(0)
    h2 = hog_features(horizontal_edges, block=1).reshape(-1, 9).sum(0)
    # gradient along x: orientation 0°/180° (bins 0 and 8); along y: 90° (bin 4)
    assert h1[[0, 8]].sum() > 0.9 * h1.sum()
    assert np.argmax(h2) == 4
    assert np.all(hog_features(IMGS) >= 0) and np.all(hog_features(IMGS) <= 1.0)


def test_registry_and_errors():
    for name, fx in FEATURES.items():
        out = fx(IMGS)
        assert out.shape[0] == 3 and out.ndim == 2, name
    assert get_feature("hog") is hog_features
    with pytest.raises(ConfigError):
        get_feature("sift")
    with pytest.raises(ConfigError):
        patchnorm_features(IMGS, shape=(30, 64), patch=8)
