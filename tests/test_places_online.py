"""Unsupervised landmark selection (thesis 2.5) and frame-aligned place matching."""

from __future__ import annotations

import numpy as np
import pytest

from cinav.errors import CinavError, ConfigError
from cinav.places.online import OnlineLandmarks, assign_landmarks, select_landmarks
from cinav.places.protocol_online import (
    BEST_MATCHING,
    THESIS_TABLE_2_7,
    THESIS_TABLE_2_8,
    OnlineProtocolConfig,
    match_traversals,
    recall_at_1,
    run_online_protocol,
)


def test_assign_landmarks_nearest_euclidean():
    L = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])
    F = np.array([[1.0, 1.0], [9.0, 2.0], [2.0, 7.0], [6.0, 4.9]])
    assert assign_landmarks(F, L).tolist() == [0, 1, 2, 1]


def test_select_landmarks_on_separated_clusters_is_sorted_and_one_per_cluster():
    rng = np.random.default_rng(0)
    centres = rng.choice([-10.0, 10.0], size=(4, 30))
    X = np.repeat(centres, 25, axis=0) + rng.normal(0, 0.5, size=(100, 30))
    idx = select_landmarks(X, alpha=0.5)
    assert np.all(np.diff(idx) > 0)
    assert sorted({int(i) // 25 for i in idx}) == [0, 1, 2, 3]
    model = OnlineLandmarks(0.5).fit_features(X)
    lab = model.predict_features(X)
    # a staircase: one landmark per block of 25 frames
    assert np.all(np.diff(lab) >= 0)


def test_thesis_tables_are_copied():
    assert THESIS_TABLE_2_7[1] == (0.83, 0.75, 0.76, 0.60, 0.69, 0.64)
    assert THESIS_TABLE_2_8[1] == (0.86, 0.80, 0.81, 0.70, 0.77, 0.78)
    assert all(len(v) == 6 for v in (*THESIS_TABLE_2_7.values(), *THESIS_TABLE_2_8.values()))


def test_recall_at_1():
    assert recall_at_1([0, 1, 2, 9]) == 0.75
    assert recall_at_1([2, 4, 1], tolerance=2) == pytest.approx(2 / 3)


def test_match_traversals_on_shifted_synthetic_frames():
    rng = np.random.default_rng(0)
    ref = rng.uniform(0, 255, size=(30, 36, 64))
    query = 0.5 * ref + 40 + rng.normal(0, 3, size=ref.shape)  # darker, noisy
    for feature in ("patchnorm", "hog"):
        pred = match_traversals(ref, query, method=feature, size=None)
        assert recall_at_1(pred, tolerance=0) == 1.0
    with pytest.raises(ConfigError):
        match_traversals(ref, query, filter="kalman")
    with pytest.warns(DeprecationWarning, match="feature= is deprecated, use method="):
        old = match_traversals(ref, query, feature="hog", size=None)
    assert old.tolist() == pred.tolist()


def test_online_protocol_config_is_frozen_checked_and_round_trips():
    cfg = OnlineProtocolConfig(alpha=0.35, feature="hog", size=[80, 30], max_jump=None)
    assert cfg.size == (80, 30)
    assert OnlineProtocolConfig.from_dict(cfg.to_dict()) == cfg
    assert (
        OnlineProtocolConfig.from_dict(OnlineProtocolConfig().to_dict()) == OnlineProtocolConfig()
    )
    for bad in ({"alpha": 0}, {"noise": "l1"}, {"feature": "sift"}, {"size": (80,)},
                {"window": 0}, {"max_jump": -1}, {"position_source": "gps"}):  # fmt: skip
        with pytest.raises(ConfigError):
            OnlineProtocolConfig(**bad)


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory):
    from cinav.datasets.optical_walk import read_walk
    from cinav.simulate.optical_walk import simulate_walk

    out = tmp_path_factory.mktemp("walk") / "walk1"
    simulate_walk(1, out, travels=3, seed=0, max_frames=150)
    return read_walk(out)


def test_online_protocol_on_a_simulated_walk(short_walk):
    res = run_online_protocol(short_walk)
    assert res.path == 1
    assert 3 <= res.n_landmarks <= 40
    stair = res.recognitions[0]
    assert np.mean(np.diff(stair) >= 0) >= 0.9  # mostly monotone staircase on travel 1
    for gt, raw, filt in zip(res.ground_truth, res.raw_rates, res.filtered_rates, strict=True):
        majority = np.bincount(gt).max() / len(gt)  # always answering the commonest landmark
        assert raw > majority and filt > majority
    assert res.raw_rates[0] >= 0.8
    d = res.as_dict()
    assert d["thesis_table_2_7"] == list(THESIS_TABLE_2_7[1]) and len(d["raw_rates"]) == 3
    md = res.to_markdown()
    assert "thesis 2.8, path 1" in md and md.count("\n|") >= 5
    same = run_online_protocol(short_walk, OnlineProtocolConfig())
    assert same.raw_rates == res.raw_rates


def test_online_protocol_with_another_recognition_feature_keeps_the_map(short_walk):
    """HOG recognition on the DCT's landmarks: same map, its own recognitions, sane rates."""
    dct = run_online_protocol(short_walk)
    hog = run_online_protocol(short_walk, OnlineProtocolConfig(recognition_feature="hog"))
    assert np.array_equal(hog.landmark_frames, dct.landmark_frames)
    for gt_h, gt_d in zip(hog.ground_truth, dct.ground_truth, strict=True):
        assert np.array_equal(gt_h, gt_d)  # truth depends on the map, not the feature
    assert any(
        not np.array_equal(a, b) for a, b in zip(hog.recognitions, dct.recognitions, strict=True)
    )
    for gt, raw in zip(hog.ground_truth, hog.raw_rates, strict=True):
        assert raw > np.bincount(gt).max() / len(gt)
    with pytest.raises(CinavError):
        OnlineProtocolConfig(recognition_feature="sift")


# measured on this data with BEST_MATCHING (HOG + sequence filter, ds = 20, contrast window
# 30, parameters chosen once for both pairs): 0.805 and 0.885; DCT nearest: 0.455 and 0.025
GP_MEASURED = {("day_left", "day_right"): 0.805, ("day_right", "night_right"): 0.885}


def test_gardens_point_best_method_reaches_the_measured_recall(gardens_point):
    from cinav.datasets.image_sequence import read_traversals

    trav = read_traversals(gardens_point)
    frames = {n: [trav[n][i] for i in range(len(trav[n]))] for n in trav.names}
    for (ref, query), measured in GP_MEASURED.items():
        pred = match_traversals(frames[ref], frames[query], **BEST_MATCHING)
        r = recall_at_1(pred, tolerance=2)
        assert r >= max(0.60, measured - 0.03), (ref, query, r)
