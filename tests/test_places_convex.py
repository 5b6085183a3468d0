"""Landmarks, the k-NN landmark classifier and the section 2.4 convex-coordinate protocol."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.decomposition import PCA

from cinav import ConfigError, InputError
from cinav.lattice import EIHA, laam_endmembers, unmix
from cinav.places.landmarks import (
    LandmarkClassifier,
    arc_length,
    knn_predict,
    landmark_positions,
    nearest_landmark,
    training_views,
)
from cinav.places.protocol_convex import (
    THESIS_TABLES,
    ConvexProtocolConfig,
    convex_protocol,
    match_traversals,
    recall_within,
    run_convex_protocol,
)


def _l_path():
    # 0 → (10, 0) → (10, 10), one point every 0.5: length 20
    a = np.column_stack([np.arange(0, 10, 0.5), np.zeros(20)])
    b = np.column_stack([np.full(21, 10.0), np.arange(0, 10.5, 0.5)])
    return np.vstack([a, b])


def test_landmarks_evenly_spaced_by_arc_length_on_an_l_path():
    P = _l_path()
    assert arc_length(P)[-1] == pytest.approx(20.0)
    L, idx = landmark_positions(P, 4, return_indices=True)
    # arc lengths 2.5, 7.5, 12.5, 17.5
    np.testing.assert_allclose(L, [[2.5, 0], [7.5, 0], [10, 2.5], [10, 7.5]])
    np.testing.assert_array_equal(idx, [5, 15, 25, 35])
    gt = nearest_landmark(P, L)
    assert gt[0] == 0 and gt[10] == 0  # (5, 0): tie between 0 and 1 → the lower
    assert gt[11] == 1 and gt[20] == 1  # the corner (10, 0) is 2.5 from both 1 and 2 → 1
    assert gt[21] == 2 and gt[-1] == 3
    with pytest.raises(ConfigError):
        landmark_positions(P, 0)
    with pytest.raises(InputError):
        landmark_positions(np.zeros((5, 2)), 2)


def test_training_views_keep_the_frames_nearest_each_landmark():
    P = _l_path()
    L = landmark_positions(P, 4)
    np.testing.assert_array_equal(training_views(P, L), np.arange(len(P)))
    v = training_views(P, L, 1)
    np.testing.assert_array_equal(v, [5, 15, 25, 35])
    v3 = training_views(P, L, 3)
    assert len(v3) == 12 and set(v3) >= {4, 5, 6, 14, 15, 16}


def test_knn_on_a_toy_problem_and_the_tie_rule():
    X = np.array([[0.0], [1.0], [2.0], [10.0], [11.0], [20.0]])
    y = np.array([0, 0, 0, 1, 1, 2])
    clf = LandmarkClassifier(k=1).fit(X, y)
    np.testing.assert_array_equal(clf.predict([[0.4], [10.4], [19.0]]), [0, 1, 2])
    # 3-NN: 9 has neighbours 10 (1), 11 (1), 2 (0) → 1; 16 has 20 (2), 11 (1), 10 (1) → 1
    np.testing.assert_array_equal(knn_predict(X, y, [[9.0], [16.0]], k=3), [1, 1])
    # three different classes among the 3 nearest → the nearest one's class
    Xt = np.array([[0.0], [3.0], [-5.0]])
    np.testing.assert_array_equal(knn_predict(Xt, [7, 8, 9], [[2.0], [-1.0]], k=3), [8, 7])
    assert clf.score(X, y) == 1.0
    with pytest.raises(ConfigError):
        LandmarkClassifier(k=0).fit(X, y)
    with pytest.raises(InputError):
        clf.predict(np.zeros((2, 3)))


def test_knn_agrees_with_sklearn_where_there_are_no_ties():
    from sklearn.neighbors import KNeighborsClassifier

    rng = np.random.default_rng(3)
    X = rng.normal(size=(200, 5))
    y = (X[:, 0] + X[:, 1] > 0).astype(int)  # two classes: a 3-NN vote cannot tie
    Q = rng.normal(size=(300, 5))
    ref = KNeighborsClassifier(3).fit(X, y).predict(Q)
    np.testing.assert_array_equal(knn_predict(X, y, Q, k=3), ref)
    ref1 = KNeighborsClassifier(1).fit(X, y).predict(Q)
    np.testing.assert_array_equal(knn_predict(X, y, Q, k=1), ref1)


def _toy_travels(rng, n_travels=3, n=120, d=300, noise=0.3):
    """A 1-D path past 6 random 'places'; each frame a smooth blend of neighbouring places."""
    places = rng.normal(size=(7, d)) * 5
    travels, positions = [], []
    for _ in range(n_travels):
        s = np.sort(rng.uniform(0, 6, size=n))
        lo = np.floor(s).astype(int)
        w = (s - lo)[:, None]
        frames = (1 - w) * places[lo] + w * places[lo + 1] + rng.normal(0, noise, size=(n, d))
        travels.append(frames)
        positions.append(np.column_stack([s, np.zeros(n)]))
    return travels, positions


def test_protocol_equals_the_steps_by_hand():
    rng = np.random.default_rng(0)
    travels, positions = _toy_travels(rng)
    cfg = ConvexProtocolConfig(
        n_components=20, n_landmarks=6, alpha_low=1.0, alpha_high=1.5, n_runs=2, seed=4,
        pca_sets=(10, 5), laam_sets=(5,),
    )  # fmt: skip
    res = convex_protocol(travels, positions, cfg)
    pca = PCA(20, svd_solver="full").fit(travels[0])
    Z = [pca.transform(t) for t in travels]
    L = landmark_positions(positions[0], 6)
    y = [nearest_landmark(p, L) for p in positions]

    def rates(F, k):
        clf = LandmarkClassifier(k).fit(F[0], y[0])
        return [np.mean(clf.predict(f) == t) for f, t in zip(F, y, strict=True)]

    for r in range(2):
        E = EIHA(alpha=1.0, random_state=4 + r).fit(Z[0]).endmembers_
        C = [unmix(z, E, "ls") for z in Z]
        row = res.tables["2.1"].rows[r]
        assert row.n_features == len(E)
        np.testing.assert_allclose(row.rates, rates(C, 1))
        np.testing.assert_allclose(res.tables["2.5"].rows[r].rates, rates(C, 3))
        E6 = EIHA(alpha=1.5, random_state=4 + r).fit(Z[0]).endmembers_
        np.testing.assert_allclose(
            res.tables["2.4"].rows[r].rates, rates([unmix(z, E6, "ls") for z in Z], 3)
        )
    np.testing.assert_allclose(res.tables["2.3"].rows[1].rates, rates([z[:, :5] for z in Z], 3))
    E = laam_endmembers(Z[0], 5)
    np.testing.assert_allclose(
        res.tables["2.6"].rows[0].rates, rates([unmix(z, E, "ls") for z in Z], 3)
    )
    assert res.n_train_views == 120 and res.n_components == 20
    assert set(res.tables) == {"2.1", "2.2", "2.3", "2.4", "2.5", "2.6"}


def test_protocol_validates_its_input():
    with pytest.raises(InputError, match="2 travels but 1"):
        convex_protocol([np.zeros((5, 4))] * 2, [np.zeros((5, 2))])
    with pytest.raises(InputError, match="5 frames but 4"):
        convex_protocol([np.zeros((5, 4))], [np.zeros((4, 2))])
    with pytest.raises(ConfigError):
        ConvexProtocolConfig(n_runs=0)


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory):
    from cinav.datasets.optical_walk import read_walk
    from cinav.simulate.optical_walk import simulate_walk

    out = tmp_path_factory.mktemp("walk") / "w1"
    simulate_walk(1, out, travels=3, seed=0, max_frames=150)
    return read_walk(out)


def test_seeded_protocol_on_a_short_simulated_walk(short_walk):
    cfg = ConvexProtocolConfig(
        n_components=40, n_landmarks=6, alpha_low=3.0, alpha_high=3.5, n_runs=2,
        pca_sets=(40, 10), laam_sets=(5, 10), size=(78, 30),
    )  # fmt: skip
    res = run_convex_protocol(short_walk, cfg)
    assert res.travels == ["01", "02", "03"] and res.n_frames == [150, 150, 150]
    chance = 1 / 6
    for name in ("2.3", "2.5", "2.6"):
        t = res.tables[name]
        rate2 = np.mean([r.rates[1] for r in t.rows])
        assert rate2 > 2.5 * chance, (name, rate2)
    assert res.tables["2.2"].rows[0].rates[0] == 1.0  # 1-NN on its own training frames
    again = run_convex_protocol(short_walk, cfg)
    a, b = res.as_dict(), again.as_dict()
    a.pop("seconds"), b.pop("seconds")
    assert a == b
    json.dumps(a)
    md = res.to_markdown()
    assert "Table 2.5" in md and "0.795" in md  # the thesis's numbers beside ours


def test_thesis_tables_are_consistent():
    for name, t in THESIS_TABLES.items():
        for label, row in t["rows"].items():
            assert len(row) == 8, (name, label)
            if label != "Av." and row[0] is not None:
                assert row[6] == pytest.approx(np.mean(row[:6]), abs=0.006), (name, label)


def test_match_traversals_recovers_aligned_frames():
    rng = np.random.default_rng(1)
    # 60 frames of a smooth 'scene' seen with small noise twice
    base = rng.uniform(0, 255, size=(61, 400))
    ref = [np.roll(base, -3 * i, axis=1)[:, :157] for i in range(60)]
    qry = [np.clip(f + rng.normal(0, 4, f.shape), 0, 255) for f in ref]
    for method in ("pca", "convex"):
        pred = match_traversals(
            ref, qry, method=method, n_components=20, alpha=1.0, frames_per_landmark=5
        )
        assert pred.shape == (60,)
        assert recall_within(pred, tolerance=2) > 0.9, method
    centre = match_traversals(ref, qry, method="pca", n_components=20, refine="centre")
    assert set(np.unique(centre)) <= {5, 15, 25, 35, 45, 55}
    with pytest.raises(ConfigError):
        match_traversals(ref, qry, method="dct")


def test_convex_protocol_config_is_frozen_checked_and_round_trips():
    cfg = ConvexProtocolConfig(n_runs=3, size=[80, 30], pca_sets=[20, 10], laam_sets=(5,))
    assert cfg.size == (80, 30) and cfg.pca_sets == (20, 10)
    assert ConvexProtocolConfig.from_dict(cfg.to_dict()) == cfg
    assert (
        ConvexProtocolConfig.from_dict(ConvexProtocolConfig().to_dict()) == ConvexProtocolConfig()
    )
    assert cfg.as_dict() == cfg.to_dict()
    for bad in ({"alpha_low": 0}, {"size": (80, 0)}, {"pca_sets": []}, {"laam_sets": [0]},
                {"views_per_landmark": 0}, {"seed": -1}, {"position_source": "gps"}):  # fmt: skip
        with pytest.raises(ConfigError):
            ConvexProtocolConfig(**bad)
    assert recall_within([0, 3, 2], tolerance=0) == pytest.approx(2 / 3)
