"""Lattice independence, max / min dominance and strong lattice independence.

Thesis appendix A.3 (after Ritter, Urcid and Schmalz). Vectors are the rows of ``X``.
"""

from __future__ import annotations

import numpy as np

from cinav._checks import as_real_array, check_positive

__all__ = [
    "is_lattice_independent",
    "is_max_dominant",
    "is_min_dominant",
    "is_strongly_lattice_independent",
    "lattice_dependent_mask",
]

_CHUNK_BYTES = 64 * 2**20


def _default_atol(X: np.ndarray) -> float:
    # the fixed-point test adds and subtracts data values: a few ulps of the data's scale
    scale = float(np.max(np.abs(X))) if X.size else 1.0
    return 1e-9 * max(scale, 1.0)


def lattice_dependent_mask(X: object, *, atol: float | None = None) -> np.ndarray:
    r"""For each row ``x^λ`` of ``X``: is it lattice dependent on the other rows?

    Parameters
    ----------
    X : array_like, shape (k, n)
    atol : float, optional
        Tolerance of the fixed-point comparison; default ``1e-9 · max(1, max|X|)``.

    Returns
    -------
    ndarray of bool, shape (k,)

    Notes
    -----
    The linear minimax span of a set equals the set of fixed points of its LAAM (theorem
    A.3.2 and its proof in Ritter & Urcid): ``x ∈ LMS(X')`` iff ``W_X'X' ⊞ x = x``. So ``x^λ``
    is dependent iff it is a fixed point of the memory built from ``X ∖ {x^λ}``. All
    leave-one-out memories come from one pass that keeps, per entry, the smallest and the
    second smallest ``x^ξ_i − x^ξ_j`` and which ξ gave the smallest: O(k·n²) time and O(n²)
    memory. A single vector (k = 1) is independent: the span of the empty set is empty.
    """
    Xa = as_real_array("lattice_dependent_mask: X", X, 2).astype(np.float64, copy=False)
    k, n = Xa.shape
    tol = _default_atol(Xa) if atol is None else check_positive("atol", atol)
    if k == 1:
        return np.zeros(1, dtype=bool)
    m1 = np.full((n, n), np.inf)
    m2 = np.full((n, n), np.inf)
    arg1 = np.zeros((n, n), dtype=np.intp)
    for xi in range(k):
        d = Xa[xi][:, None] - Xa[xi][None, :]
        better = d < m1
        m2 = np.where(better, m1, np.minimum(m2, d))
        arg1 = np.where(better, xi, arg1)
        m1 = np.where(better, d, m1)
    dependent = np.empty(k, dtype=bool)
    for lam in range(k):
        w = np.where(arg1 == lam, m2, m1)
        recall = (w + Xa[lam][None, :]).max(axis=1)
        dependent[lam] = bool(np.all(np.abs(recall - Xa[lam]) <= tol))
    return dependent


def is_lattice_independent(X: object, *, atol: float | None = None) -> bool:
    """True when no row of ``X`` is lattice dependent on the others (appendix A.3).

    See :func:`lattice_dependent_mask` for the fixed-point test used.

    Examples
    --------
    >>> import numpy as np
    >>> is_lattice_independent(np.array([[0., 3., 1.], [2., 0., 0.]]))
    True
    >>> # the max of two vectors lies in their linear minimax span
    >>> a, b = np.array([0., 3., 1.]), np.array([2., 0., 0.])
    >>> is_lattice_independent(np.stack([a, b, np.maximum(a, b)]))
    False
    """
    return not bool(lattice_dependent_mask(X, atol=atol).any())


def _dominance(X: np.ndarray, mode: str, atol: float | None) -> bool:
    # D^ξ[j, i] = x^ξ_j − x^ξ_i; max (min) dominance: for every λ some row j of D^λ equals,
    # entry by entry, the max (min) over ξ of the D^ξ[j, :].
    k, n = X.shape
    tol = _default_atol(X) if atol is None else check_positive("atol", atol)
    red = np.maximum if mode == "max" else np.minimum
    ext = X[0][:, None] - X[0][None, :]
    for xi in range(1, k):
        ext = red(ext, X[xi][:, None] - X[xi][None, :])
    per = max(1, _CHUNK_BYTES // max(1, n * n * 8))
    for l0 in range(0, k, per):
        blk = X[l0 : l0 + per]
        d = blk[:, :, None] - blk[:, None, :]
        rows_equal = (np.abs(d - ext[None]) <= tol).all(axis=2)  # (chunk, j)
        if not rows_equal.any(axis=1).all():
            return False
    return True


def is_max_dominant(X: object, *, atol: float | None = None) -> bool:
    r"""True when the rows of ``X`` are max dominant (appendix A.3).

    For every λ there is an index ``j_λ`` with
    ``x^λ_{j_λ} − x^λ_i = ⋁_ξ (x^ξ_{j_λ} − x^ξ_i)`` for all i.

    Notes
    -----
    Compared within ``atol`` (default ``1e-9 · max(1, max|X|)``): sets built from lattice
    memories are full of exact ties in real arithmetic (the columns of ``M_XX`` satisfy
    ``M[i, ξ] ≤ M[i, λ] + M[λ, ξ]`` with equality whenever one sample attains both maxima),
    which floating-point differences break by an ulp.
    """
    return _dominance(as_real_array("is_max_dominant: X", X, 2), "max", atol)


def is_min_dominant(X: object, *, atol: float | None = None) -> bool:
    r"""True when the rows of ``X`` are min dominant (appendix A.3).

    For every λ there is an index ``j_λ`` with
    ``x^λ_{j_λ} − x^λ_i = ⋀_ξ (x^ξ_{j_λ} − x^ξ_i)`` for all i, compared within ``atol`` as
    in :func:`is_max_dominant`.
    """
    return _dominance(as_real_array("is_min_dominant: X", X, 2), "min", atol)


def is_strongly_lattice_independent(X: object, *, atol: float | None = None) -> bool:
    """True when the rows of ``X`` are lattice independent and max or min dominant (A.3).

    Examples
    --------
    >>> import numpy as np
    >>> # columns of a LAAM are min/max dominant by construction; these are also independent
    >>> is_strongly_lattice_independent(np.array([[0., -1., -2.], [-1., 0., -1.]]))
    True
    """
    Xa = as_real_array("is_strongly_lattice_independent: X", X, 2)
    if not is_lattice_independent(Xa, atol=atol):
        return False
    return _dominance(Xa, "max", atol) or _dominance(Xa, "min", atol)
