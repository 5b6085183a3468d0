"""Lattice algebra over (R, max, min, +): the max and min products and lattice memories.

Thesis appendix A.1, equations A.1–A.3.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from cinav._checks import as_real_array
from cinav.errors import ConfigError, InputError
from cinav.lattice import _kernels

__all__ = ["lattice_memories", "max_product", "min_product"]

Backend = Literal["auto", "numpy", "numba"]
Precision = Literal["float32", "float64"] | None

# below this many inner additions the compiled kernel's call overhead is not worth it
_NUMBA_MIN_WORK = 200_000


def _product(
    a: object, b: object, mode: str, backend: Backend, dtype: Precision = None
) -> np.ndarray:
    name = "max_product" if mode == "max" else "min_product"
    if dtype not in (None, "float32", "float64"):
        raise ConfigError(f"{name}: dtype must be None, 'float32' or 'float64', got {dtype!r}")
    A = as_real_array(f"{name}: A", a, 2)
    B = as_real_array(f"{name}: B", b, (1, 2))
    if dtype is not None:
        # the check ran on the caller's values; a float64 beyond float32's range would
        # round to infinity, which the kernels must never see
        if dtype == "float32" and max(np.abs(A).max(initial=0), np.abs(B).max(initial=0)) > (
            np.finfo(np.float32).max
        ):
            raise InputError(f"{name}: values exceed float32's range; use dtype='float64'")
        A = A.astype(dtype, copy=False)
        B = B.astype(dtype, copy=False)
    if A.shape[1] != B.shape[0]:
        raise InputError(
            f"{name}: inner dimensions differ: A has shape {A.shape}, B has shape {B.shape} "
            f"(A's {A.shape[1]} columns must equal B's {B.shape[0]} rows)"
        )
    if backend not in ("auto", "numpy", "numba"):
        raise ConfigError(f"{name}: backend must be 'auto', 'numpy' or 'numba', got {backend!r}")
    if backend == "numba" and not _kernels.HAVE_NUMBA:
        raise ConfigError(
            f"{name}: backend='numba' needs numba; install it with `pip install cinav[fast]`"
        )
    if B.ndim == 1:
        return _kernels.matvec_numpy(A, B, mode)
    work = A.shape[0] * A.shape[1] * B.shape[1]
    use_numba = backend == "numba" or (
        backend == "auto" and _kernels.HAVE_NUMBA and work >= _NUMBA_MIN_WORK
    )
    if use_numba:
        return _kernels.matmat_numba(A, B, mode)
    return _kernels.matmat_numpy(A, B, mode)


def max_product(
    a: object, b: object, *, backend: Backend = "auto", dtype: Precision = None
) -> np.ndarray:
    r"""Max product ``C = A ⊞ B`` with ``c_ij = max_k (a_ik + b_kj)``.

    Parameters
    ----------
    a : array_like, shape (m, k)
    b : array_like, shape (k, n) or (k,)
        A matrix, or a vector (then the result is a vector of length ``m``).
    backend : {"auto", "numpy", "numba"}
        ``"auto"`` uses the compiled kernel when numba is installed and the product is large
        enough to pay for the call, the pure-numpy twin otherwise.
    dtype : {None, "float32", "float64"}
        The precision of the sums. ``None`` keeps the inputs' (``float32`` when both are
        ``float32``, ``float64`` otherwise). ``"float32"``, where the caller accepts inputs
        rounded to single precision, runs 8 AVX2 lanes instead of 4 and moves half the bytes.

    Returns
    -------
    ndarray, shape (m, n) or (m,)
        Of ``dtype``, or as described there when it is ``None``.

    Notes
    -----
    Thesis eq. A.2. The numpy twin loops over ``k`` with in-place updates, so that its
    temporaries never exceed one output-sized block: a 1000×230 ⊞ 230×1000 product allocates
    about 16 MB instead of the 1.8 GB of a broadcast. The compiled kernel works on ``Bᵀ`` in
    2×2 register blocks and L2-sized column tiles shared out over the cores; max and min are
    exact, so both give the same numbers.

    Examples
    --------
    >>> import numpy as np
    >>> max_product(np.array([[0., 1.], [2., -1.]]), np.array([[1., 0.], [0., 3.]]))
    array([[1., 4.],
           [3., 2.]])
    """
    return _product(a, b, "max", backend, dtype)


def min_product(
    a: object, b: object, *, backend: Backend = "auto", dtype: Precision = None
) -> np.ndarray:
    r"""Min product ``C = A ⊟ B`` with ``c_ij = min_k (a_ik + b_kj)``.

    Parameters, returns, precision and memory behaviour as :func:`max_product` (thesis eq.
    A.3).

    Examples
    --------
    >>> import numpy as np
    >>> min_product(np.array([[0., 1.], [2., -1.]]), np.array([[1., 0.], [0., 3.]]))
    array([[ 1.,  0.],
           [-1.,  2.]])
    """
    return _product(a, b, "min", backend, dtype)


def lattice_memories(
    X: object, Y: object | None = None, *, backend: Backend = "auto"
) -> tuple[np.ndarray, np.ndarray]:
    r"""Lattice associative memories ``W_XY`` and ``M_XY`` from row-wise pattern pairs.

    ``W_XY = ⋀_ξ [y^ξ × (−x^ξ)']`` and ``M_XY = ⋁_ξ [y^ξ × (−x^ξ)']``, i.e.
    ``W[i, j] = min_ξ (y^ξ_i − x^ξ_j)`` and ``M[i, j] = max_ξ (y^ξ_i − x^ξ_j)``.

    Parameters
    ----------
    X : array_like, shape (k, n)
        The k input patterns, one per row.
    Y : array_like, shape (k, m), optional
        The k output patterns. Omitted, the memories are autoassociative (LAAM, ``Y = X``);
        given, heteroassociative (LHAM).

    Returns
    -------
    W, M : ndarray, shape (m, n)
        Recall with ``max_product(W, x)`` (robust to erosive noise, ``x̃ ≤ x``) and
        ``min_product(M, x)`` (robust to dilative noise, ``x̃ ≥ x``). For a LAAM both recall
        every stored pattern perfectly: ``W ⊞ x^ξ = x^ξ = M ⊟ x^ξ``.

    Notes
    -----
    Thesis eq. A.1. The outer "product" of a column and a row reduces to ``y_i − x_j``, so
    ``W_XY = Yᵀ ⊟ (−X)`` and ``M_XY = Yᵀ ⊞ (−X)``: the memories reuse the product kernels.

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[0., 2., 1.], [1., 0., 3.]])
    >>> W, M = lattice_memories(X)
    >>> W
    array([[ 0., -2., -2.],
           [-1.,  0., -3.],
           [ 1., -1.,  0.]])
    >>> max_product(W, X[1])
    array([1., 0., 3.])
    """
    Xa = as_real_array("lattice_memories: X", X, 2)
    if Y is None:
        Ya = Xa
    else:
        Ya = as_real_array("lattice_memories: Y", Y, 2)
        if Ya.shape[0] != Xa.shape[0]:
            raise InputError(
                "lattice_memories: X and Y must hold the same number of patterns (rows), got "
                f"X with shape {Xa.shape} and Y with shape {Ya.shape}"
            )
    yt = np.ascontiguousarray(Ya.T)
    neg_x = -Xa
    W = _product(yt, neg_x, "min", backend)
    M = _product(yt, neg_x, "max", backend)
    return W, M
