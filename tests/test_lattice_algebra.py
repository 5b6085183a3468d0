"""Max / min products and lattice associative memories (thesis A.1, eq. A.1–A.3)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cinav import CinavError, ConfigError, InputError
from cinav.lattice import _kernels, lattice_memories, max_product, min_product

A3 = np.array([[0.0, 1.0, 2.0], [3.0, -1.0, 0.0], [-2.0, 4.0, 1.0]])
B3 = np.array([[1.0, 0.0, -1.0], [2.0, 2.0, 0.0], [0.0, -3.0, 5.0]])

numba_only = pytest.mark.skipif(not _kernels.HAVE_NUMBA, reason="numba (cinav[fast]) not installed")
BACKENDS = ["numpy", pytest.param("numba", marks=numba_only)]


# --- hand-computed products (worked on paper) ---------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_max_product_3x3_by_hand(backend):
    # c_ij = max_k (a_ik + b_kj), e.g. c_02 = max(0-1, 1+0, 2+5) = 7
    expected = np.array([[3.0, 3.0, 7.0], [4.0, 3.0, 5.0], [6.0, 6.0, 6.0]])
    np.testing.assert_array_equal(max_product(A3, B3, backend=backend), expected)


@pytest.mark.parametrize("backend", BACKENDS)
def test_min_product_3x3_by_hand(backend):
    # c_ij = min_k (a_ik + b_kj), e.g. c_11 = min(3+0, -1+2, 0-3) = -3
    expected = np.array([[1.0, -1.0, -1.0], [0.0, -3.0, -1.0], [-1.0, -2.0, -3.0]])
    np.testing.assert_array_equal(min_product(A3, B3, backend=backend), expected)


def test_matrix_vector_products_by_hand():
    b = B3[:, 0]
    np.testing.assert_array_equal(max_product(A3, b), [3.0, 4.0, 6.0])
    np.testing.assert_array_equal(min_product(A3, b), [1.0, 0.0, -1.0])
    assert max_product(A3, b).shape == (3,)


def test_autoassociative_memories_by_hand():
    X = np.array([[0.0, 2.0, 1.0], [1.0, 0.0, 3.0]])
    W, M = lattice_memories(X)
    np.testing.assert_array_equal(W, [[0, -2, -2], [-1, 0, -3], [1, -1, 0]])
    np.testing.assert_array_equal(M, [[0, 1, -1], [2, 0, 1], [2, 3, 0]])


def test_heteroassociative_memories_by_hand():
    X = np.array([[0.0, 1.0], [2.0, 0.0]])
    Y = np.array([[1.0], [0.0]])
    W, M = lattice_memories(X, Y)
    # W[0, j] = min(y^1 - x^1_j, y^2 - x^2_j) = min((1, 0), (-2, 0))
    np.testing.assert_array_equal(W, [[-2.0, 0.0]])
    np.testing.assert_array_equal(M, [[1.0, 0.0]])
    # stored pairs are recalled: W ⊞ x^1 = max(-2+0, 0+1) = 1 = y^1
    np.testing.assert_array_equal(max_product(W, X[0]), Y[0])
    np.testing.assert_array_equal(min_product(M, X[1]), Y[1])


# --- the numpy twin and the compiled kernel agree -------------------------------------------


@numba_only
@settings(max_examples=40, deadline=None)
@given(
    m=st.integers(1, 9),
    k=st.integers(1, 9),
    n=st.integers(1, 9),
    seed=st.integers(0, 2**31),
    single=st.booleans(),
)
def test_numba_and_numpy_twins_agree(m, k, n, seed, single):
    rng = np.random.default_rng(seed)
    dtype = np.float32 if single else np.float64
    a = rng.normal(size=(m, k)).astype(dtype)
    b = rng.normal(size=(k, n)).astype(dtype)
    for fn in (max_product, min_product):
        got = fn(a, b, backend="numba")
        ref = fn(a, b, backend="numpy")
        assert got.dtype == ref.dtype == dtype
        np.testing.assert_array_equal(got, ref)


def test_products_equal_broadcast_definition():
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(40, 23)), rng.normal(size=(23, 31))
    full = a[:, :, None] + b[None, :, :]
    np.testing.assert_array_equal(max_product(a, b), full.max(axis=1))
    np.testing.assert_array_equal(min_product(a, b), full.min(axis=1))
    np.testing.assert_array_equal(max_product(a, b[:, 0]), full[:, :, 0].max(axis=1))


def test_numpy_twin_memory_is_bounded():
    # a 1000×230 ⊞ 230×1000 product must not allocate more than about 200 MB
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(1000, 230)), rng.normal(size=(230, 1000))
    tracemalloc.start()
    try:
        c = max_product(a, b, backend="numpy")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert c.shape == (1000, 1000)
    assert peak < 200 * 2**20, f"peak {peak / 2**20:.0f} MB"
    # the same block size keeps matrix-vector products small too
    i = int(rng.integers(1000))
    np.testing.assert_array_equal(c[i], (a[i][:, None] + b).max(axis=0))


def test_integer_and_boolean_inputs_become_float64():
    out = max_product(np.array([[1, 2]]), np.array([[True], [False]]))
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, [[2.0]])


# --- lattice memories: perfect recall and robustness ----------------------------------------

int_patterns = st.integers(1, 6).flatmap(
    lambda k: st.integers(1, 8).flatmap(
        lambda n: arrays(np.int64, (k, n), elements=st.integers(-20, 20))
    )
)


@settings(max_examples=60, deadline=None)
@given(X=int_patterns)
def test_laam_perfect_recall_exact_on_integer_patterns(X):
    X = X.astype(float)
    W, M = lattice_memories(X)
    for x in X:
        np.testing.assert_array_equal(max_product(W, x), x)
        np.testing.assert_array_equal(min_product(M, x), x)
    # the whole stored set at once: W ⊞ Xᵀ = Xᵀ
    np.testing.assert_array_equal(max_product(W, X.T), X.T)


@settings(max_examples=40, deadline=None)
@given(
    X=arrays(
        np.float64, st.tuples(st.integers(1, 5), st.integers(1, 12)), elements=st.floats(-1e3, 1e3)
    )
)
def test_laam_perfect_recall_on_real_patterns(X):
    # on arbitrary floats the sums x_i - x_j + x_j may round by an ulp: equal to 1e-12
    W, M = lattice_memories(X)
    np.testing.assert_allclose(max_product(W, X.T), X.T, rtol=0, atol=1e-9)
    np.testing.assert_allclose(min_product(M, X.T), X.T, rtol=0, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(X=int_patterns, data=st.data())
def test_w_robust_to_erosive_noise_exactly_when_kernel_condition_holds(X, data):
    # Ritter–Sussner–Díaz de León: W ⊞ x̃ = x^γ iff x̃ ≤ x^γ and for every i some j keeps
    # x̃_j = x^γ_j where γ attains W_ij (W_ij = x^γ_i - x^γ_j)
    X = X.astype(float)
    W, M = lattice_memories(X)
    g = data.draw(st.integers(0, X.shape[0] - 1))
    x = X[g]
    drop = data.draw(arrays(np.int64, x.shape, elements=st.integers(0, 5))).astype(float)
    xe = x - drop  # erosive noise
    attain = W == (x[:, None] - x[None, :])
    intact = xe == x
    condition = bool(np.all((attain & intact[None, :]).any(axis=1)))
    recall = max_product(W, xe)
    assert np.all(recall <= x)  # never overshoots
    assert np.all(recall >= xe)  # W_ii = 0
    assert np.array_equal(recall, x) == condition
    # and the dual statement for M and dilative noise
    xd = x + drop
    attain_m = M == (x[:, None] - x[None, :])
    condition_m = bool(np.all((attain_m & intact[None, :]).any(axis=1)))
    recall_m = min_product(M, xd)
    assert np.all(recall_m >= x)
    assert np.array_equal(recall_m, x) == condition_m


@settings(max_examples=40, deadline=None)
@given(X=int_patterns, data=st.data())
def test_w_not_robust_to_dilative_noise(X, data):
    X = X.astype(float)
    W, M = lattice_memories(X)
    x = X[data.draw(st.integers(0, X.shape[0] - 1))]
    j = data.draw(st.integers(0, x.size - 1))
    xd = x.copy()
    xd[j] += data.draw(st.integers(1, 5))
    assert not np.array_equal(max_product(W, xd), x)  # W ⊞ x̃ ≥ x̃ > x at j
    xe = x.copy()
    xe[j] -= data.draw(st.integers(1, 5))
    assert not np.array_equal(min_product(M, xe), x)


@settings(max_examples=40, deadline=None)
@given(X=int_patterns, y=st.lists(st.integers(-30, 30), min_size=8, max_size=8))
def test_w_recall_is_a_closure(X, y):
    # x ↦ W ⊞ x is idempotent and extensive: its image is the fixed-point set F(X)
    X = X.astype(float)
    y = np.asarray(y[: X.shape[1]], dtype=float)
    W, _ = lattice_memories(X)
    once = max_product(W, y)
    assert np.all(once >= y)
    np.testing.assert_array_equal(max_product(W, once), once)


# --- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("a", "b", "needle"),
    [
        (np.ones((2, 3)), np.ones((4, 2)), "(2, 3)"),
        (np.ones((2, 3)), np.ones(4), "(4,)"),
        (np.array([[np.nan, 1.0]]), np.ones((2, 1)), "NaN"),
        (np.array([[np.inf, 1.0]]), np.ones((2, 1)), "infinite"),
        (np.ones((0, 3)), np.ones((3, 2)), "(0, 3)"),
        (np.ones((2, 2), dtype=complex), np.ones((2, 2)), "complex"),
        (np.array([["a", "b"]]), np.ones((2, 1)), "dtype"),
        (np.ones(3), np.ones((3, 2)), "2-D"),
        (np.ones((2, 2, 2)), np.ones((2, 2)), "(2, 2, 2)"),
    ],
)
def test_bad_products_raise_cinav_error_naming_the_shapes(a, b, needle):
    for fn in (max_product, min_product):
        with pytest.raises(InputError) as info:
            fn(a, b)
        assert needle in str(info.value)
        assert isinstance(info.value, CinavError)


def test_bad_memories_raise():
    with pytest.raises(InputError, match=r"\(3, 2\).*\(2, 2\)"):
        lattice_memories(np.ones((3, 2)), np.ones((2, 2)))
    with pytest.raises(InputError, match="NaN"):
        lattice_memories(np.array([[np.nan]]))


def test_bad_backend():
    with pytest.raises(CinavError, match="backend"):
        max_product(A3, B3, backend="cuda")


@numba_only
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_tiled_kernel_matches_twin_across_tiles(monkeypatch, dtype):
    # a tiny L2 budget makes many column tiles, with odd rows, odd columns and ragged tiles
    monkeypatch.setattr(_kernels, "L2_TILE_BYTES", 700)
    monkeypatch.setattr(_kernels, "L1_ROWS_BYTES", 300)  # blocks of 2 rows (4 for float32)
    rng = np.random.default_rng(11)
    a = rng.normal(size=(7, 31)).astype(dtype)
    b = rng.normal(size=(31, 45)).astype(dtype)
    assert _kernels.column_tile(45, 31, np.dtype(dtype).itemsize, 2) < 45
    assert _kernels.row_block(31, np.dtype(dtype).itemsize) < 7
    for fn in (max_product, min_product):
        np.testing.assert_array_equal(fn(a, b, backend="numba"), fn(a, b, backend="numpy"))


def test_column_tiles_fit_l2_and_share_out_evenly():
    # 1000 columns of 230 float64 (1.8 MB) in 192 kB tiles: 10 needed, 10 is a multiple of 2
    tile = _kernels.column_tile(1000, 230, 8, 2)
    assert tile % 2 == 0
    assert tile * 230 * 8 <= _kernels.L2_TILE_BYTES
    assert -(-1000 // tile) % 2 == 0
    # a product smaller than one tile is still cut in one chunk per thread
    assert _kernels.column_tile(40, 5, 8, 4) == 10


@pytest.mark.parametrize("backend", BACKENDS)
def test_float32_precision_on_request(backend):
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(30, 12)), rng.normal(size=(12, 20))
    got = max_product(a, b, backend=backend, dtype="float32")
    assert got.dtype == np.float32
    ref = max_product(a.astype(np.float32), b.astype(np.float32), backend="numpy")
    np.testing.assert_array_equal(got, ref)
    assert min_product(a, b, dtype="float64").dtype == np.float64
    with pytest.raises(ConfigError):
        max_product(a, b, dtype="float16")  # type: ignore[arg-type]
    with pytest.raises(InputError):
        max_product(np.full((2, 2), 1e300), np.ones((2, 2)), dtype="float32")
