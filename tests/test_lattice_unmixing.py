"""Unmixing under the linear mixing model (thesis A.2, eq. A.4–A.5) and convex coordinates."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize, nnls
from sklearn.decomposition import PCA
from sklearn.exceptions import NotFittedError
from sklearn.pipeline import make_pipeline

from cinav import ConfigError, InputError
from cinav.lattice import EIHA, METHODS, ConvexCoordinates, unmix


def problem(seed, m=5, d=12, n=20):
    rng = np.random.default_rng(seed)
    S = rng.normal(size=(m, d))
    A = rng.dirichlet(np.ones(m), size=n)
    return S, A


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(1, 6), extra=st.integers(0, 20))
@pytest.mark.parametrize("method", METHODS)
def test_exact_mixture_returns_its_abundances(method, seed, m, extra):
    S, A = problem(seed, m=m, d=m + extra)
    X = A @ S
    np.testing.assert_allclose(unmix(X, S, method), A, atol=1e-7)


def test_ls_is_the_thesis_formula():
    S, _ = problem(1)
    X = np.random.default_rng(2).normal(size=(7, 12))
    St = S.T  # the thesis's d × M matrix
    ref = (np.linalg.inv(St.T @ St) @ St.T @ X.T).T
    np.testing.assert_allclose(unmix(X, S, "ls"), ref, atol=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_constrained_variants_respect_their_constraints_and_are_optimal(seed):
    rng = np.random.default_rng(seed)
    S = rng.normal(size=(4, 9))
    X = rng.normal(size=(6, 9)) * 2.0  # far from any mixture: constraints are active
    s1 = unmix(X, S, "sum-to-one")
    np.testing.assert_allclose(s1.sum(axis=1), 1.0, atol=1e-10)
    nn = unmix(X, S, "nonneg")
    assert (nn >= 0).all()
    fc = unmix(X, S, "fcls")
    assert (fc >= 0).all()
    np.testing.assert_allclose(fc.sum(axis=1), 1.0, atol=1e-12)

    def cost(a, x):
        return float(np.sum((a @ S - x) ** 2))

    for i, x in enumerate(X):
        # NNLS on the reduced problem = scipy's NNLS on the full d × m matrix
        np.testing.assert_allclose(nn[i], nnls(S.T, x)[0], atol=1e-8)
        # sum-to-one and FCLS are no worse than a general QP solver
        cons = [{"type": "eq", "fun": lambda a: a.sum() - 1.0}]
        ref = minimize(cost, np.full(4, 0.25), args=(x,), constraints=cons, method="SLSQP")
        assert cost(s1[i], x) <= ref.fun + 1e-7
        ref = minimize(
            cost, np.full(4, 0.25), args=(x,), constraints=cons, bounds=[(0, None)] * 4,
            method="SLSQP", options={"ftol": 1e-12},
        )  # fmt: skip
        assert cost(fc[i], x) <= ref.fun + 1e-6


def test_vector_in_vector_out():
    S, A = problem(3)
    a = unmix(A[0] @ S, S)
    assert a.shape == (5,)
    np.testing.assert_allclose(a, A[0], atol=1e-10)


def test_rank_deficient_ls_returns_minimum_norm():
    S = np.array([[1.0, 0.0], [1.0, 0.0]])
    np.testing.assert_allclose(unmix(np.array([2.0, 0.0]), S, "ls"), [1.0, 1.0])


@pytest.mark.parametrize(
    ("X", "S", "needle"),
    [
        (np.ones((3, 4)), np.ones((2, 5)), "(3, 4)"),
        (np.ones(4), np.ones((2, 5)), "(2, 5)"),
        (np.ones((3, 4)), np.ones(4), "(4,)"),
        (np.array([[np.nan, 1.0]]), np.ones((1, 2)), "NaN"),
        (np.ones((3, 2)), np.ones((0, 2)), "(0, 2)"),
        (np.ones((3, 2), dtype=object), np.ones((1, 2)), "object"),
    ],
)
def test_unmix_bad_input(X, S, needle):
    with pytest.raises(InputError) as info:
        unmix(X, S)
    assert needle in str(info.value)


def test_unmix_bad_method():
    with pytest.raises(ConfigError, match="fcls"):
        unmix(np.ones((2, 2)), np.eye(2), method="exact")


# --- ConvexCoordinates ----------------------------------------------------------------------


def test_convex_coordinates_chains_eiha_and_unmixing():
    rng = np.random.default_rng(0)
    E = 10 * rng.normal(size=(6, 80))
    A = rng.dirichlet(np.full(6, 0.3), size=500)
    X = A @ E + 0.05 * rng.normal(size=(500, 80))
    cc = ConvexCoordinates(alpha=2.0, random_state=0).fit(X)
    ref = EIHA(alpha=2.0, random_state=0).fit(X)
    np.testing.assert_array_equal(cc.endmembers_, ref.endmembers_)
    Z = cc.transform(X)
    assert Z.shape == (500, ref.n_endmembers_)
    np.testing.assert_allclose(Z, unmix(X, ref.endmembers_))
    # the endmembers found are near-pure samples, so coordinates are near-abundances
    assert ref.n_endmembers_ == 6
    assert np.median(np.abs(Z.sum(axis=1) - 1)) < 0.01
    perm = A[ref.indices_].argmax(axis=1)  # which true endmember each found one is
    assert np.median(np.abs(Z - A[:, perm])) < 0.05


def test_convex_coordinates_other_sources():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(100, 10))
    laam = ConvexCoordinates("laam", n_endmembers=4, method="fcls").fit(X)
    Z = laam.transform(X)
    assert Z.shape == (100, 4)
    assert (Z >= 0).all()
    fixed = ConvexCoordinates(X[:3]).fit(X)
    np.testing.assert_array_equal(fixed.endmembers_, X[:3])
    est = ConvexCoordinates(EIHA(alpha=1.0, random_state=2)).fit(X)
    assert est.endmembers_.shape[1] == 10
    pipe = make_pipeline(PCA(5, random_state=0), ConvexCoordinates(alpha=1.0, random_state=0))
    assert pipe.fit_transform(X).shape[0] == 100


def test_convex_coordinates_errors():
    X = np.random.default_rng(2).normal(size=(20, 4))
    with pytest.raises(NotFittedError):
        ConvexCoordinates().transform(X)
    with pytest.raises(ConfigError, match="eiha"):
        ConvexCoordinates("vca").fit(X)
    with pytest.raises(InputError, match=r"\(2, 3\)"):
        ConvexCoordinates(np.ones((2, 3))).fit(X)
    with pytest.raises(ConfigError, match="method"):
        ConvexCoordinates(method="bad").fit(X)


def test_ill_conditioned_endmembers_take_the_orthogonal_path():
    # two nearly equal endmembers: the normal equations are too ill-conditioned, the
    # orthogonal factorisation still solves the problem
    S = np.array([[1.0, 0.0, 0.0], [1.0, 1e-9, 0.0], [0.0, 0.0, 1.0]])
    a = np.array([0.2, 0.3, 0.5])
    for method in ("ls", "sum-to-one"):
        got = unmix(a @ S, S, method)
        np.testing.assert_allclose(got @ S, a @ S, atol=1e-9)
    np.testing.assert_allclose(unmix(a @ S, S, "sum-to-one").sum(), 1.0, atol=1e-9)


def test_convex_coordinates_scikit_learn_checks():
    from sklearn.utils.estimator_checks import check_estimator

    res = check_estimator(ConvexCoordinates(alpha=1.0), on_fail=None)
    failed = {r["check_name"] for r in res if r["status"] == "failed"}
    assert failed <= {"check_dtype_object"}, failed
    X = np.random.default_rng(0).normal(size=(30, 4))
    with pytest.raises(InputError, match="has 3 features, but ConvexCoordinates is expecting 4"):
        ConvexCoordinates(alpha=1.0).fit(X).transform(X[:, :3])
