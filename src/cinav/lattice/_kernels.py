"""Compiled and pure-numpy kernels of the max / min products (private).

The numba kernels are optional (``pip install cinav[fast]``); the numpy twins are always
available and the tests check that both give the same numbers.
"""

from __future__ import annotations

import numpy as np

try:  # numba is an optional extra
    import numba

    from cinav._numba import njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised when the extra is absent
    numba = None  # type: ignore[assignment]
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "matmat_numba", "matmat_numpy", "matvec_numpy"]

#: temporary memory (bytes) the numpy twin may use per block, on top of the output
BLOCK_BYTES = 32 * 2**20


def matmat_numpy(a: np.ndarray, b: np.ndarray, mode: str) -> np.ndarray:
    """``c_ij = max_k (a_ik + b_kj)`` (mode ``"max"``) or the min, in pure numpy.

    Loops over the inner index ``k`` with in-place updates, so that the only temporaries are
    one block of the output's size: memory stays at about twice the output, whatever ``k``.
    """
    m, kdim = a.shape
    n = b.shape[1]
    dtype = np.result_type(a, b)
    out = np.empty((m, n), dtype=dtype)
    reduce_ = np.maximum if mode == "max" else np.minimum
    rows = max(1, BLOCK_BYTES // max(1, n * dtype.itemsize))
    for r0 in range(0, m, rows):
        r1 = min(m, r0 + rows)
        blk = out[r0:r1]
        np.add(a[r0:r1, 0:1], b[0:1, :], out=blk)
        tmp = np.empty_like(blk)
        for k in range(1, kdim):
            np.add(a[r0:r1, k : k + 1], b[k : k + 1, :], out=tmp)
            reduce_(blk, tmp, out=blk)
    return out


def matvec_numpy(a: np.ndarray, x: np.ndarray, mode: str) -> np.ndarray:
    """``y_i = max_k (a_ik + x_k)`` (or the min), in row blocks of bounded memory."""
    m, kdim = a.shape
    dtype = np.result_type(a, x)
    out = np.empty(m, dtype=dtype)
    rows = max(1, BLOCK_BYTES // max(1, kdim * dtype.itemsize))
    for r0 in range(0, m, rows):
        r1 = min(m, r0 + rows)
        s = a[r0:r1] + x[None, :]
        out[r0:r1] = s.max(axis=1) if mode == "max" else s.min(axis=1)
    return out


if HAVE_NUMBA:
    # fastmath lets LLVM vectorise the max/min; it is safe because every public entry point
    # rejects NaN and infinity before calling these kernels.

    @njit(parallel=True, cache=True, fastmath=True)
    def _matmat_max(a, b, out):  # pragma: no cover - compiled
        m, kdim = a.shape
        n = b.shape[1]
        for i in numba.prange(m):
            row = out[i]
            ai0 = a[i, 0]
            for j in range(n):
                row[j] = ai0 + b[0, j]
            for k in range(1, kdim):
                aik = a[i, k]
                bk = b[k]
                for j in range(n):
                    row[j] = max(row[j], aik + bk[j])

    @njit(parallel=True, cache=True, fastmath=True)
    def _matmat_min(a, b, out):  # pragma: no cover - compiled
        m, kdim = a.shape
        n = b.shape[1]
        for i in numba.prange(m):
            row = out[i]
            ai0 = a[i, 0]
            for j in range(n):
                row[j] = ai0 + b[0, j]
            for k in range(1, kdim):
                aik = a[i, k]
                bk = b[k]
                for j in range(n):
                    row[j] = min(row[j], aik + bk[j])


def matmat_numba(a: np.ndarray, b: np.ndarray, mode: str) -> np.ndarray:
    """The compiled twin of :func:`matmat_numpy` (requires numba)."""
    if not HAVE_NUMBA:  # pragma: no cover - guarded by the caller
        raise RuntimeError("numba is not installed")
    dtype = np.result_type(a, b)
    a = np.ascontiguousarray(a, dtype=dtype)
    b = np.ascontiguousarray(b, dtype=dtype)
    out = np.empty((a.shape[0], b.shape[1]), dtype=dtype)
    (_matmat_max if mode == "max" else _matmat_min)(a, b, out)
    return out
