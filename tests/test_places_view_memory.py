"""Dual-LHAM view memory (thesis 2.3): binarisation, recall, XOR rule, maps, protocol."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from cinav.errors import ConfigError
from cinav.lattice import lattice_memories, max_product, min_product
from cinav.places.protocol_lham import LHAMProtocolConfig, match_traversals, run_lham_protocol
from cinav.places.view_memory import (
    CORRECT,
    MULTIPLE,
    MULTIPLE_OUTCOME,
    NONE,
    NONE_OUTCOME,
    WRONG,
    DualLHAMMemory,
    binarise,
    fixed_spacing_indices,
    map_unsupervised,
    outcome_fractions,
    staircase,
    xor_outcomes,
)


def blob_view(centre, size=(40, 60), radius=5, bright=None):
    """Mid-gray view with one dark disc at ``centre`` and an optional bright disc."""
    yy, xx = np.mgrid[: size[0], : size[1]]
    img = np.full(size, 128.0)
    img[(yy - centre[0]) ** 2 + (xx - centre[1]) ** 2 <= radius**2] = 10.0
    if bright is not None:
        img[(yy - bright[0]) ** 2 + (xx - bright[1]) ** 2 <= radius**2] = 250.0
    return img


# --- binarise ---------------------------------------------------------------------------


def test_binarise_thresholds_hand_computed():
    img = np.full((6, 6), 100.0)
    img[1:3, 1:3] = 0.0
    img[4, 4] = 255.0
    x1, x2 = binarise(img, blob_size=1, downsample=1)
    assert np.array_equal(~x1, img == 0.0)  # dark spots are the black (False) pixels of X1
    assert np.array_equal(x2, img == 255.0)


def test_binarise_removes_small_blobs():
    img = blob_view((20, 20), radius=6, bright=(20, 45))
    img[5, 50] = 0.0  # a single dark pixel
    img[35, 5] = 255.0  # a single bright pixel
    x1, x2 = binarise(img, blob_size=3, downsample=1)
    assert x1[5, 50] and not x2[35, 5]
    assert not x1[20, 20] and x2[20, 45]  # the big blobs survive


@pytest.mark.parametrize("s", [3, 5])
def test_closing_opening_equal_scipy_away_from_border(s):
    rng = np.random.default_rng(1)
    img = ndimage.uniform_filter(rng.normal(128, 40, (30, 40)), 3)
    x1, x2 = binarise(img, blob_size=s, downsample=1)
    r1, r2 = binarise(img, blob_size=1, downsample=1)
    p = 2 * s
    st_ = np.ones((s, s), bool)
    c = ndimage.binary_closing(np.pad(r1, p, mode="edge"), st_)[p:-p, p:-p]
    o = ndimage.binary_opening(np.pad(r2, p, mode="edge"), st_)[p:-p, p:-p]
    inner = (slice(s, -s), slice(s, -s))  # the edge handling differs within s pixels
    assert np.array_equal(x1[inner], c[inner]) and np.array_equal(x2[inner], o[inner])
    assert not np.array_equal(r1, x1) or not np.array_equal(r2, x2)  # the filters did act


def test_binarise_downsample_shape_and_errors():
    x1, x2 = binarise(np.zeros((242, 628)) + np.arange(628), downsample=2)
    assert x1.shape == x2.shape == (121, 314)
    with pytest.raises(ConfigError):
        binarise(np.zeros((4, 4)), downsample=0)


# --- recall -------------------------------------------------------------------------------


def test_stored_view_recognised_and_unrelated_not():
    views = [blob_view((20, 15), bright=(10, 45)), blob_view((25, 45), bright=(30, 10))]
    mem = DualLHAMMemory(blob_size=1, downsample=1).fit(views)
    assert mem.recognise(views[0]).tolist() == [True, False]
    assert mem.localise(views[1]) == 1
    unrelated = blob_view((8, 30), bright=(32, 30))
    assert mem.localise(unrelated) == NONE


def test_shifted_blob_strict_vs_tolerant_vs_margin():
    stored = blob_view((20, 30), radius=6)
    shifted = blob_view((20, 32), radius=6)  # 2 px to the right
    strict = DualLHAMMemory(blob_size=1, downsample=1).fit([stored])
    assert not strict.recognise(shifted)[0]
    v = strict.violations(shifted)[0]
    assert 0 < v < 0.5
    assert (
        DualLHAMMemory(tolerance=0.5, blob_size=1, downsample=1).fit([stored]).recognise(shifted)[0]
    )
    margin = DualLHAMMemory(spot_margin=2, blob_size=1, downsample=1).fit([stored])
    assert margin.recognise(shifted)[0]


def test_darkened_copy_gated_or_rejected():
    view = blob_view((20, 30), bright=(10, 10))
    dark = view * 0.5
    gated = DualLHAMMemory(blob_size=1, downsample=1, luminosity_tolerance=20).fit([view])
    assert not gated.gate(dark)[0] and not gated.recognise(dark)[0]
    assert np.isinf(gated.violations(dark)[0])
    # dynamic thresholds: a uniform darkening leaves the binary images unchanged
    ungated = DualLHAMMemory(blob_size=1, downsample=1, luminosity_tolerance=None).fit([view])
    assert ungated.recognise(dark)[0]
    # darkening only a region adds dark pixels: erosive noise, M fails
    local = view.copy()
    local[:, 40:] *= 0.05
    assert not ungated.recognise(local)[0]


def _lattice_reference(stored1, stored2, q1, q2):
    y = np.ones((1, 1))
    _, M = lattice_memories(stored1.ravel()[None].astype(float), y)
    W, _ = lattice_memories(stored2.ravel()[None].astype(float), y)
    m = min_product(M, q1.ravel()[:, None].astype(float))[0, 0]
    w = max_product(W, q2.ravel()[:, None].astype(float))[0, 0]
    return int(m), int(w)


def test_bitwise_equals_lattice_algebra_on_small_images():
    rng = np.random.default_rng(3)
    views = [ndimage.uniform_filter(rng.normal(128, 50, (9, 13)), 2) for _ in range(4)]
    queries = views + [v + rng.normal(0, 15, v.shape) for v in views]
    mem = DualLHAMMemory(blob_size=1, downsample=1, luminosity_tolerance=None).fit(views)
    stored = [binarise(v, blob_size=1, downsample=1) for v in views]
    for q in queries:
        q1, q2 = binarise(q, blob_size=1, downsample=1)
        m, w = mem.lattice_outputs(q)
        ref = [_lattice_reference(s1, s2, q1, q2) for s1, s2 in stored]
        assert m.tolist() == [r[0] for r in ref] and w.tolist() == [r[1] for r in ref]
        assert mem.recognise(q).tolist() == [r == (1, 1) for r in ref]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 70), st.sampled_from([0.0, 0.7, 1.0]))
def test_bitwise_equals_lattice_random_binary(seed, n, p_equal):
    """Random binary patterns (including the all-0 / all-1 degenerate recalls)."""
    rng = np.random.default_rng(seed)
    mem = DualLHAMMemory(blob_size=1, downsample=1, luminosity_tolerance=None)
    s1, s2 = rng.random((1, n)) < 0.5, rng.random((1, n)) < 0.5
    if rng.random() < 0.3:
        s1[:], s2[:] = False, True
    q1 = np.where(rng.random((1, n)) < p_equal, s1, rng.random((1, n)) < 0.5)
    q2 = np.where(rng.random((1, n)) < p_equal, s2, rng.random((1, n)) < 0.5)
    if rng.random() < 0.3:
        q1[:], q2[:] = True, False
    enc = mem.encode(np.zeros((1, n)))  # the shape; replace its content by the patterns
    from cinav.places.view_memory import EncodedView, _pack

    def ev(b1, b2):
        return EncodedView(
            _pack(b1), _pack(b2), int(b1.sum()), int(b2.sum()), n, enc.shape, 0.0, b1, b2
        )

    mem.add(ev(s1, s2))
    m, w = mem.lattice_outputs(ev(q1, q2))
    assert (int(m[0]), int(w[0])) == _lattice_reference(s1, s2, q1, q2)


# --- XOR rule, staircase ------------------------------------------------------------------


def test_xor_outcomes_hand_made_table():
    R = np.array(
        [
            [1, 0, 0],  # truth 0: correct
            [0, 1, 0],  # truth 2: wrong
            [1, 1, 0],  # multiple
            [0, 0, 0],  # none
            [0, 0, 1],  # truth 2: correct
        ],
        dtype=bool,
    )
    truth = [0, 2, 0, 1, 2]
    out = xor_outcomes(R, truth)
    assert out.tolist() == [CORRECT, WRONG, MULTIPLE_OUTCOME, NONE_OUTCOME, CORRECT]
    f = outcome_fractions(out)
    assert f == {"correct": 0.4, "wrong": 0.2, "multiple": 0.2, "none": 0.2}
    assert staircase(R).tolist() == [1, 2, 0, -1, 3]


def test_localise_multiple():
    v = blob_view((20, 30))
    mem = DualLHAMMemory(blob_size=1, downsample=1).fit([v, v])
    assert mem.localise(v) == MULTIPLE
    assert mem.rank(v).tolist() == [0, 1]


# --- maps ---------------------------------------------------------------------------------


def test_fixed_spacing_every_60_cm():
    x = np.arange(0, 3001, 50.0)  # a frame every 5 cm along x
    odo = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    idx = fixed_spacing_indices(odo, 600.0)
    assert idx.tolist() == [0, 12, 24, 36, 48, 60]
    x2 = np.array([0, 250, 550, 650, 1100, 1250])  # uneven steps
    idx2 = fixed_spacing_indices(np.column_stack([x2, 0 * x2]), 600.0)
    assert idx2.tolist() == [0, 3, 5]


def test_unsupervised_map_stores_new_views_only():
    a, b = blob_view((20, 15), bright=(10, 45)), blob_view((25, 45), bright=(30, 10))
    mem = DualLHAMMemory(blob_size=1, downsample=1)
    idx = map_unsupervised(mem, [a, a, b, a, b, b])
    assert idx.tolist() == [0, 2] and len(mem) == 2


def test_match_traversals_on_permuted_copies():
    rng = np.random.default_rng(5)
    ref = [ndimage.uniform_filter(rng.normal(128, 60, (60, 90)), 5) for _ in range(8)]
    order = [3, 1, 7, 0]
    qry = [ref[i] + rng.normal(0, 1, ref[i].shape) for i in order]
    got = match_traversals(ref, qry, method="rank", size=None, downsample=1)
    assert got.tolist() == order
    strict = match_traversals(ref, [ref[i] for i in order], size=None, downsample=1)
    assert strict.tolist() == order
    with pytest.raises(ConfigError):
        match_traversals(ref, qry, method="nope")
    # the old keyword works for one release, with a warning, and gives the same answer
    with pytest.warns(DeprecationWarning, match="mode= is deprecated, use method="):
        old = match_traversals(ref, qry, mode="rank", size=None, downsample=1)
    assert old.tolist() == got.tolist()
    with pytest.raises(ConfigError, match="give method= only"):
        match_traversals(ref, qry, method="best", mode="rank", size=None, downsample=1)
    with pytest.raises(TypeError, match="unexpected keyword argument 'nope'"):
        match_traversals(ref, qry, nope=1)


def test_lham_protocol_config_is_frozen_checked_and_round_trips():
    import dataclasses

    cfg = LHAMProtocolConfig(map_mode="unsupervised", query_travels=[2, 1], tolerance=0.5)
    assert cfg.query_travels == (2, 1)
    assert LHAMProtocolConfig.from_dict(cfg.to_dict()) == cfg
    assert LHAMProtocolConfig.from_dict(LHAMProtocolConfig().to_dict()) == LHAMProtocolConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.tolerance = 0.1  # type: ignore[misc]
    for bad in ({"map_mode": "grid"}, {"spacing_mm": 0}, {"tolerance": 1.5},
                {"blob_size": 0}, {"query_travels": [-1]}, {"max_frames": 0}):  # fmt: skip
        with pytest.raises(ConfigError):
            LHAMProtocolConfig(**bad)


# --- protocol on a simulated walk -------------------------------------------------------


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory):
    from cinav.datasets.optical_walk import read_walk
    from cinav.simulate.optical_walk import simulate_walk

    out = tmp_path_factory.mktemp("walk")
    simulate_walk(1, out, travels=3, seed=0, max_frames=150)
    return read_walk(out)


def test_protocol_on_simulated_walk(short_walk):
    strict = run_lham_protocol(short_walk, LHAMProtocolConfig())
    tolerant = run_lham_protocol(short_walk, LHAMProtocolConfig(tolerance=0.5))
    n_map = len(strict.map_indices)
    assert 10 <= n_map <= 16  # ~7.5 m of travel, a view every 60 cm
    t2s, t2t = strict.travels[0], tolerant.travels[0]
    assert t2s.n_frames == 150 and len(t2s.staircase) == 150
    assert sum(t2s.fractions.values()) == pytest.approx(1.0)
    # strict recall is brittle: more "none" than tolerant recall
    assert t2s.fractions["none"] > t2t.fractions["none"]
    assert t2t.fractions["correct"] > t2t.fractions["wrong"]
    # the least-violation ranking localises far above chance (1 / n_map)
    assert t2s.rank1_correct > 3.0 / n_map
    assert t2s.views_per_s > 0
