"""Lattice independence, dominance, strong lattice independence (thesis A.3)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cinav import InputError
from cinav.lattice import (
    is_lattice_independent,
    is_max_dominant,
    is_min_dominant,
    is_strongly_lattice_independent,
    lattice_dependent_mask,
    lattice_memories,
    max_product,
)

int_sets = st.integers(1, 6).flatmap(
    lambda k: st.integers(1, 7).flatmap(
        lambda n: arrays(np.int64, (k, n), elements=st.integers(-6, 6))
    )
)


def brute_dependent(X):
    """Leave-one-out, straight from the definition: x^λ ∈ F(X∖x^λ) with a fresh LAAM."""
    out = []
    for lam in range(X.shape[0]):
        rest = np.delete(X, lam, axis=0)
        if rest.shape[0] == 0:
            out.append(False)
            continue
        W, _ = lattice_memories(rest)
        out.append(bool(np.allclose(max_product(W, X[lam]), X[lam])))
    return np.array(out)


def brute_dominant(X, mode):
    k, n = X.shape
    red = max if mode == "max" else min
    for lam in range(k):
        found = False
        for j in range(n):
            if all(
                X[lam, j] - X[lam, i] == red(X[xi, j] - X[xi, i] for xi in range(k))
                for i in range(n)
            ):
                found = True
                break
        if not found:
            return False
    return True


@settings(max_examples=80, deadline=None)
@given(X=int_sets)
def test_dependence_mask_equals_definition(X):
    X = X.astype(float)
    np.testing.assert_array_equal(lattice_dependent_mask(X), brute_dependent(X))


@settings(max_examples=80, deadline=None)
@given(X=int_sets)
def test_dominance_equals_definition(X):
    X = X.astype(float)
    assert is_max_dominant(X) == brute_dominant(X, "max")
    assert is_min_dominant(X) == brute_dominant(X, "min")


@settings(max_examples=60, deadline=None)
@given(X=int_sets, data=st.data())
def test_a_minimax_combination_is_dependent(X, data):
    # x = ⋁_j ⋀_ξ (a_ξj + x^ξ) lies in the linear minimax span by definition
    X = X.astype(float)
    k = X.shape[0]
    J = data.draw(st.integers(1, 3))
    a = data.draw(arrays(np.int64, (J, k), elements=st.integers(-5, 5))).astype(float)
    combo = np.max([np.min(a[j][:, None] + X, axis=0) for j in range(J)], axis=0)
    mask = lattice_dependent_mask(np.vstack([X, combo]))
    assert mask[-1]
    assert not is_lattice_independent(np.vstack([X, combo]))


def test_hand_examples():
    a, b = np.array([0.0, 3.0, 1.0]), np.array([2.0, 0.0, 0.0])
    assert is_lattice_independent(np.stack([a, b]))
    assert not is_lattice_independent(np.stack([a, b, np.minimum(a, b)]))
    assert not is_lattice_independent(np.stack([a, a + 4.0]))  # a translate
    assert is_lattice_independent(a[None, :])  # one vector: the empty span
    # in the plane, F(X) is the band min(x1-x2) ≤ y1-y2 ≤ max(x1-x2): a middle vector is inside
    P = np.array([[0.0, 0.0], [0.0, 2.0], [0.0, 1.0]])
    np.testing.assert_array_equal(lattice_dependent_mask(P), [False, False, True])


def test_few_generic_high_dimensional_vectors_are_independent():
    X = np.random.default_rng(0).normal(size=(10, 50))
    assert is_lattice_independent(X)


def test_laam_columns_are_dominant_by_construction():
    # A.3: "per construction, the column vectors of LAAM are min or max dominant": the
    # columns of W_XX are max dominant (j = their own index), those of M_XX min dominant
    X = np.random.default_rng(1).normal(size=(30, 6))
    W, M = lattice_memories(X)
    assert is_max_dominant(W.T)
    assert is_min_dominant(M.T)
    assert not is_min_dominant(W.T)
    # on generic data all columns are independent, hence strongly lattice independent
    assert is_strongly_lattice_independent(W.T)
    assert is_strongly_lattice_independent(M.T)


def test_strong_lattice_independence():
    assert is_strongly_lattice_independent(np.array([[0.0, -1.0, -2.0], [-1.0, 0.0, -1.0]]))
    a, b = np.array([0.0, 3.0, 1.0]), np.array([2.0, 0.0, 0.0])
    assert not is_strongly_lattice_independent(np.stack([a, b, np.maximum(a, b)]))


def test_predicates_reject_bad_input():
    for fn in (is_lattice_independent, is_max_dominant, is_min_dominant):
        with pytest.raises(InputError, match=r"\(3,\)"):
            fn(np.ones(3))
        with pytest.raises(InputError, match="NaN"):
            fn(np.array([[np.nan, 1.0]]))


def test_dominance_tolerates_rounding_of_exact_ties():
    # on low-rank data the columns of M_XX tie in real arithmetic (M[i,ξ] = M[i,λ] + M[λ,ξ]
    # when one sample attains both maxima); an exact float comparison called them not dominant
    rng = np.random.default_rng(0)
    X = rng.dirichlet(np.full(8, 0.3), size=300) @ (10 * rng.normal(size=(8, 230)))
    W, M = lattice_memories(X)
    assert is_min_dominant(M.T)
    assert is_max_dominant(W.T)
    assert not is_min_dominant(M.T, atol=0.0)  # the ulp-level ties really are there
