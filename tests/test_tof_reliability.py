"""The reliability filter of Algorithm 3.1: R = I·D (eq. 3.1) and our adaptive threshold."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cinav.tof.reliability import (
    RELIABILITY_THRESHOLD,
    adaptive_threshold,
    filter_points,
    reliability_mask,
)


def test_adaptive_threshold_by_hand():
    """Five returns, R = 1e4, 1e5, 1e6, 1e7, 1e8: log10 R = 4..8, median 6, MAD 1 decade.

    exp(median − k·1.4826·MAD) in natural logs: ln R has median 6 ln 10 and MAD ln 10, so with
    k = 1 the bound is 10^(6 − 1.4826) = 10^4.5174 ≈ 32 920.
    """
    amp = np.array([1.0, 10.0, 100.0, 1000.0, 10000.0])
    dist = np.full(5, 1e4)
    t = adaptive_threshold(amp, dist, k=1.0)
    assert t == pytest.approx(10 ** (6 - 1.4826), rel=1e-12)
    # k = 0: the median itself, 1e6 (below the thesis's 6e6 cap)
    assert adaptive_threshold(amp, dist, k=0.0) == pytest.approx(1e6, rel=1e-12)


def test_adaptive_threshold_caps_at_the_thesis_value():
    """Uniformly bright returns (R = 1e8 everywhere, MAD 0): the bound is the cap, 6e6 · cap."""
    amp, dist = np.full(10, 1e4), np.full(10, 1e4)
    assert adaptive_threshold(amp, dist) == RELIABILITY_THRESHOLD
    assert adaptive_threshold(amp, dist, cap=2.0) == 2 * RELIABILITY_THRESHOLD
    # below the cap the MAD-free bound is the common value itself
    assert adaptive_threshold(np.full(4, 10.0), np.full(4, 100.0)) == pytest.approx(1000.0)


def test_adaptive_threshold_ignores_pixels_without_a_return():
    """Zero amplitude or distance (no return), NaN and inf are left out of the statistics."""
    amp = np.array([1.0, 10.0, 100.0, 1000.0, 10000.0, 0.0, 5.0, np.nan, np.inf])
    dist = np.array([1e4] * 5 + [1e4, 0.0, 1e4, 1e4])
    assert adaptive_threshold(amp, dist, k=1.0) == pytest.approx(10 ** (6 - 1.4826), rel=1e-12)


def test_adaptive_threshold_with_no_return_is_the_cap():
    assert adaptive_threshold(np.zeros(5), np.zeros(5)) == RELIABILITY_THRESHOLD
    assert (
        adaptive_threshold(np.zeros((0,)), np.zeros((0,)), cap=0.5) == 0.5 * RELIABILITY_THRESHOLD
    )


def test_adaptive_threshold_cuts_ambiguous_returns_of_a_frame():
    """The docstring's case on a 144×176 frame: 5 % of outlying low returns fall below it."""
    rng = np.random.default_rng(0)
    amp = rng.normal(4000, 400, (144, 176)).clip(1)
    low = rng.random((144, 176)) < 0.05
    amp[low] = 5.0
    dist = np.full((144, 176), 2000.0)
    t = adaptive_threshold(amp, dist)
    keep = reliability_mask(amp, dist, t)
    assert not keep[low].any()
    assert keep[~low].mean() > 0.99  # the valid cluster stays (±3 robust σ)


positive = st.floats(1e-3, 1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    arrays(np.float64, st.integers(1, 60), elements=positive),
    st.floats(0.0, 6.0),
    st.floats(0.01, 10.0),
)
def test_adaptive_threshold_properties(amp, k, cap):
    dist = np.full_like(amp, 1500.0)
    t = adaptive_threshold(amp, dist, k=k, cap=cap)
    r = amp * dist
    assert math.isfinite(t) and t > 0
    assert t <= RELIABILITY_THRESHOLD * cap * (1 + 1e-12)  # never above the cap
    assert t <= float(np.median(r)) * (1 + 1e-9)  # never above the median: k ≥ 0
    # larger k: a lower (or equal) bound
    assert adaptive_threshold(amp, dist, k=k + 1.0, cap=cap) <= t * (1 + 1e-12)
    # scale invariance below the cap: R × s moves the bound by s
    s = 2.0
    t_lo = adaptive_threshold(amp, dist, k=k, cap=np.inf)
    assert adaptive_threshold(amp * s, dist, k=k, cap=np.inf) == pytest.approx(s * t_lo, rel=1e-9)
    # the order of the pixels does not matter
    assert adaptive_threshold(amp[::-1], dist, k=k, cap=cap) == pytest.approx(t, rel=1e-12)


def test_filter_points_adaptive_equals_explicit_threshold():
    """``threshold="adaptive"`` is filter_points with adaptive_threshold of that frame."""
    rng = np.random.default_rng(3)
    shape = (144, 176)
    amp = rng.normal(3000, 500, shape).clip(1)
    amp[rng.random(shape) < 0.1] = 3.0
    dist = rng.uniform(500, 4000, shape)
    x, y = rng.uniform(-1500, 1500, shape), rng.uniform(-1500, 1500, shape)
    z = dist
    cam_a, rob_a = filter_points(amp, dist, x, y, z, threshold="adaptive")
    t = adaptive_threshold(amp, dist)
    cam_t, rob_t = filter_points(amp, dist, x, y, z, threshold=t)
    np.testing.assert_array_equal(cam_a, cam_t)
    np.testing.assert_array_equal(rob_a, rob_t)
    assert len(cam_a) < np.count_nonzero(reliability_mask(amp, dist, 0.0))
