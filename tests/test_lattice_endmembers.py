"""EIHA (algorithm A.1), on-line EIHA (A.2) and endmembers from the LAAM matrix (A.3)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from sklearn.base import clone

from cinav import ConfigError, InputError
from cinav.lattice import (
    EIHA,
    OnlineEIHA,
    is_lattice_independent,
    laam_endmembers,
    lattice_memories,
    max_product,
    min_product,
)
from cinav.lattice.endmembers import _cover_matrix


def lmm_data(seed=0, n=1000, d=230, m=8, noise=0.1):
    rng = np.random.default_rng(seed)
    E = 10 * rng.normal(size=(m, d))
    A = rng.dirichlet(np.full(m, 0.3), size=n)
    return A @ E + noise * rng.normal(size=(n, d)), A, E


# --- a naive, sample-by-sample reference of the chosen reading ------------------------------


def recalls(sig, plus, minus):
    """The thesis's own operators on the one-signature memories of ``sig``."""
    x = sig.astype(float)[None, :]
    W, M = lattice_memories(x)
    y_plus = min_product(M, plus.astype(float))
    y_minus = max_product(W, minus.astype(float))
    return np.array_equal(y_plus, x[0]), np.array_equal(y_minus, x[0])


def reference_induction(F, plus, minus, rows, mode, state=None):
    """Algorithm A.1 step 4 / A.2 step 3, one sample at a time, as the docstrings specify."""
    sigs, vecs, scores, idx = state or ([], [], [], [])
    for f, fp, fm, r in zip(F, plus, minus, rows, strict=True):
        if mode == "interval":
            cover = [k for k, s in enumerate(sigs) if all(recalls(s, fp, fm))]
            if not cover:
                ks = None
            else:
                ham = [int((s != (f > 0)).sum()) for s in (sigs[k] for k in cover)]
                ks = [cover[int(np.argmin(ham))]]
        else:  # shared memories on all signatures
            if sigs:
                X = np.array(sigs, dtype=float)
                W, M = lattice_memories(X)
                yp = min_product(M, fp.astype(float))
                ym = max_product(W, fm.astype(float))
                kp = [k for k, s in enumerate(X) if np.array_equal(s, yp)]
                km = [k for k, s in enumerate(X) if np.array_equal(s, ym)]
                ks = None if not kp or not km else list(dict.fromkeys([kp[0], km[0]]))
            else:
                ks = None
        if ks is None:
            sigs.append(f > 0)
            vecs.append(f)
            scores.append(float((f * (2.0 * (f > 0) - 1)).sum()))
            idx.append(int(r))
            continue
        for k in ks:
            sc = float((f * (2.0 * sigs[k] - 1)).sum())
            if sc > scores[k]:
                scores[k], vecs[k], idx[k] = sc, f, int(r)
    return sigs, vecs, scores, idx


small_data = st.integers(2, 7).flatmap(
    lambda d: st.integers(2, 30).flatmap(
        lambda n: arrays(np.float64, (n, d), elements=st.floats(-10, 10, width=32))
    )
)


@settings(max_examples=60, deadline=None)
@given(
    sigs=arrays(bool, st.tuples(st.integers(1, 4), st.just(6))),
    plus=arrays(bool, st.tuples(st.integers(1, 5), st.just(6))),
    data=st.data(),
)
def test_per_signature_test_is_the_one_signature_lattice_memory(sigs, plus, data):
    minus = data.draw(arrays(bool, plus.shape))
    got = _cover_matrix(sigs, plus, minus)
    assert got.shape == (plus.shape[0], sigs.shape[0])
    for i in range(plus.shape[0]):
        for k in range(sigs.shape[0]):
            assert bool(got[i, k]) == all(recalls(sigs[k], plus[i], minus[i]))


@settings(max_examples=50, deadline=None)
@given(X=small_data, alpha=st.floats(0.0, 2.0), seed=st.integers(0, 100))
@pytest.mark.parametrize("recall", ["interval", "memory"])
def test_eiha_matches_the_sample_by_sample_reference(recall, X, alpha, seed):
    model = EIHA(alpha=alpha, recall=recall, prune_dependent=False, random_state=seed).fit(X)
    n = X.shape[0]
    first = int(np.random.default_rng(seed).integers(n))
    order = np.concatenate([[first], np.delete(np.arange(n), first)])
    F = X[order] - X.mean(axis=0)
    s = X.std(axis=0)
    sigs, _, _, idx = reference_induction(F, F + alpha * s > 0, F - alpha * s > 0, order, recall)
    np.testing.assert_array_equal(model.indices_, idx)
    np.testing.assert_array_equal(model.signatures_, np.array(sigs))
    np.testing.assert_array_equal(model.endmembers_, X[idx])


@settings(max_examples=40, deadline=None)
@given(X=small_data, alpha=st.floats(0.0, 3.0), seed=st.integers(0, 100))
def test_eiha_output_is_lattice_independent(X, alpha, seed):
    model = EIHA(alpha=alpha, random_state=seed).fit(X)
    assert 1 <= model.n_endmembers_ <= X.shape[0]
    assert is_lattice_independent(model.endmembers_)
    np.testing.assert_array_equal(model.endmembers_, X[model.indices_])


def test_eiha_finds_the_pure_samples_of_a_linear_mixture():
    X, A, _ = lmm_data(seed=0)
    model = EIHA(alpha=3.0, random_state=0).fit(X)
    # 8 true endmembers; every one found once, by a nearly pure sample
    assert model.n_endmembers_ == 8
    abund = A[model.indices_]
    assert len(set(abund.argmax(axis=1))) == 8
    assert abund.max(axis=1).min() > 0.85
    assert is_lattice_independent(model.endmembers_)


def test_eiha_count_falls_with_alpha_on_a_linear_mixture():
    X, _, _ = lmm_data(seed=1, n=600)
    counts = [EIHA(alpha=a, random_state=0).fit(X).n_endmembers_ for a in (1.0, 2.0, 3.0, 5.0)]
    assert counts == sorted(counts, reverse=True)
    assert counts[0] > 2 * counts[2]


def test_literal_reading_makes_most_samples_endmembers():
    # the reason for the chosen reading (module docstring): shared memories recall lattice
    # combinations, not stored signatures
    X, _, _ = lmm_data(seed=2, n=300)
    ours = EIHA(alpha=3.0, random_state=0).fit(X).n_endmembers_
    literal = EIHA(alpha=3.0, recall="memory", prune_dependent=False, random_state=0).fit(X)
    assert literal.n_endmembers_ > 10 * ours


def test_eiha_same_seed_same_result_and_seed_matters():
    X, _, _ = lmm_data(seed=3, n=400)
    a = EIHA(alpha=2.0, random_state=7).fit(X)
    b = EIHA(alpha=2.0, random_state=7).fit(X)
    np.testing.assert_array_equal(a.indices_, b.indices_)
    firsts = {int(EIHA(alpha=2.0, random_state=s).fit(X).indices_[0]) for s in range(6)}
    assert len(firsts) > 1
    g = EIHA(alpha=2.0, random_state=np.random.default_rng(7)).fit(X)
    assert g.n_endmembers_ >= 1


def test_eiha_sklearn_contract():
    model = EIHA(alpha=2.5, random_state=1)
    assert model.fit(np.eye(5)) is model
    assert clone(model).get_params() == model.get_params()
    assert model.n_features_in_ == 5
    assert model.mean_.shape == model.scale_.shape == (5,)
    assert "alpha=2.5" in repr(model)


@pytest.mark.parametrize(
    ("kwargs", "X", "err", "needle"),
    [
        ({}, np.array([[np.nan, 1.0]]), InputError, "(1, 2)"),
        ({}, np.ones(4), InputError, "(4,)"),
        ({}, np.ones((0, 3)), InputError, "(0, 3)"),
        ({"alpha": -1.0}, np.ones((3, 2)), ConfigError, "alpha"),
        ({"alpha": "big"}, np.ones((3, 2)), ConfigError, "alpha"),
        ({"recall": "lattice"}, np.ones((3, 2)), ConfigError, "recall"),
        ({"random_state": "x"}, np.ones((3, 2)), ConfigError, "random_state"),
    ],
)
def test_eiha_bad_input(kwargs, X, err, needle):
    with pytest.raises(err) as info:
        EIHA(**kwargs).fit(X)
    assert needle in str(info.value)


# --- on-line EIHA ---------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(X=small_data, alpha=st.floats(0.0, 2.0), cuts=st.lists(st.integers(1, 29), max_size=4))
@pytest.mark.parametrize("recall", ["interval", "memory"])
def test_online_partial_fit_in_chunks_equals_reference(recall, X, alpha, cuts):
    n = X.shape[0]
    bounds = sorted({0, n, *[c for c in cuts if c < n]})
    model = OnlineEIHA(alpha=alpha, recall=recall)
    for a, b in itertools.pairwise(bounds):
        model.partial_fit(X[a:b])
    tol = alpha * np.sqrt(np.mean(X * X, axis=1))[:, None]
    sigs, vecs, _, idx = reference_induction(X, X + tol > 0, X - tol > 0, np.arange(n), recall)
    np.testing.assert_array_equal(model.indices_, idx)
    np.testing.assert_array_equal(model.endmembers_, np.array(vecs))
    np.testing.assert_array_equal(model.signatures_, np.array(sigs))
    assert model.n_samples_seen_ == n
    whole = OnlineEIHA(alpha=alpha, recall=recall).fit(X)
    np.testing.assert_array_equal(whole.indices_, model.indices_)


def test_online_starts_from_the_first_sample_and_streams_vectors():
    rng = np.random.default_rng(0)
    X = np.cumsum(rng.normal(size=(300, 20)), axis=0)
    model = OnlineEIHA(alpha=0.5)
    for x in X:
        model.partial_fit(x)
    assert model._state.created[0] == 0
    batch = OnlineEIHA(alpha=0.5).fit(X)
    np.testing.assert_array_equal(model.indices_, batch.indices_)
    # refitting restarts the stream
    again = batch.fit(X[:50])
    assert again.n_samples_seen_ == 50


def test_online_noise_options():
    rng = np.random.default_rng(1)
    X = np.cumsum(rng.normal(size=(200, 30)), axis=0)
    counts = [OnlineEIHA(alpha=a, noise="max").fit(X).n_endmembers_ for a in (0.05, 0.5, 2.0)]
    assert counts[0] >= counts[1] >= counts[2]
    custom = OnlineEIHA(alpha=1.0, noise=lambda F: np.full(F.shape[0], 3.0)).fit(X)
    assert custom.n_endmembers_ >= 1
    with pytest.raises(ConfigError, match="noise"):
        OnlineEIHA(noise="loud").fit(X)
    with pytest.raises(ConfigError, match="scale"):
        OnlineEIHA(noise=lambda F: np.ones(2)).fit(X)


def test_online_feature_mismatch():
    model = OnlineEIHA().partial_fit(np.ones((3, 4)))
    with pytest.raises(InputError, match=r"5 features.*expecting 4"):
        model.partial_fit(np.ones((2, 5)))


# --- endmembers from the LAAM matrix --------------------------------------------------------


def test_laam_endmembers_are_shifted_columns_of_m():
    X = np.random.default_rng(0).normal(size=(80, 12))
    E, idx = laam_endmembers(X, 5, return_indices=True)
    _, M = lattice_memories(X)
    np.testing.assert_allclose(E, M[:, idx].T + X.min(axis=0)[idx][:, None])
    assert len(set(idx.tolist())) == 5
    # the shift puts candidate j at the data's minimum along its own dimension
    np.testing.assert_allclose(E[np.arange(5), idx], X.min(axis=0)[idx])


def test_laam_endmembers_deterministic_and_least_redundant():
    X = np.random.default_rng(4).normal(size=(60, 10))
    E1, i1 = laam_endmembers(X, 4, return_indices=True)
    E2, i2 = laam_endmembers(X, 4, return_indices=True)
    np.testing.assert_array_equal(E1, E2)
    np.testing.assert_array_equal(i1, i2)
    _, M = lattice_memories(X)
    V = M.T + X.min(axis=0)[:, None]
    rho = np.abs(np.corrcoef(V))
    # the second pick is the least correlated with the first
    others = [j for j in range(10) if j != i1[0]]
    assert i1[1] == others[int(np.argmin(rho[i1[0], others]))]
    # and the set is strongly lattice independent on generic data
    from cinav.lattice import is_strongly_lattice_independent

    assert is_strongly_lattice_independent(E1)


def test_laam_endmembers_bad_count():
    X = np.ones((5, 3)) + np.arange(3)
    for bad in (0, 4, 2.5, True):
        with pytest.raises(ConfigError, match=r"\[1, 3\]"):
            laam_endmembers(X, bad)


def test_laam_endmembers_drop_dependent_columns_on_low_rank_data():
    X, _, _ = lmm_data(seed=0, n=300)
    from cinav.lattice import is_strongly_lattice_independent

    for k in (5, 15, 30):
        assert is_strongly_lattice_independent(laam_endmembers(X, k))
    # identical samples: every column of M is a translate of one vector, one survives
    same = np.tile(np.arange(4.0), (6, 1))
    assert laam_endmembers(same, 1).shape == (1, 4)
    with pytest.raises(ConfigError, match="only 1 of the 4"):
        laam_endmembers(same, 2)


def test_a_duplicate_never_replaces_its_own_endmember():
    # found by hypothesis: bit-different scores of equal vectors made a duplicate "more
    # extreme" than the original
    X = np.array([[3.0, 0.0, 2.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    for seed in range(5):
        model = EIHA(alpha=0.0, random_state=seed, prune_dependent=False).fit(X)
        first = int(np.random.default_rng(seed).integers(3))
        # the earliest presented of the two equal rows keeps the class
        twin = first if first in (1, 2) else 1
        assert twin in model.indices_.tolist()


def test_one_dimensional_data_keeps_one_endmember():
    # in R¹ every vector is a translate of any other: one lattice independent vector at most
    X = np.arange(10.0)[:, None]
    model = EIHA(alpha=0.0, random_state=0).fit(X)
    assert model.n_endmembers_ == 1
    assert laam_endmembers(X, 1).shape == (1, 1)


@pytest.mark.parametrize(
    "est",
    [EIHA(), OnlineEIHA()],
    ids=["EIHA", "OnlineEIHA"],
)
def test_scikit_learn_estimator_checks(est):
    # every check passes except one deliberate deviation: object arrays are a wrong dtype
    # here (a CinavError naming the shape), not silently converted
    from sklearn.utils.estimator_checks import check_estimator

    failed = {
        r["check_name"] for r in check_estimator(est, on_fail=None) if r["status"] == "failed"
    }
    assert failed <= {"check_dtype_object"}, failed
