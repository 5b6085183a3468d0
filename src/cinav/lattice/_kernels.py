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

__all__ = [
    "HAVE_NUMBA",
    "column_tile",
    "matmat_numba",
    "matmat_numpy",
    "matvec_numpy",
    "row_block",
]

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


#: bytes of B's columns (rows of Bᵀ) one core keeps in its L2 cache while it sweeps A
L2_TILE_BYTES = 192 * 2**10
#: bytes of A's rows kept in L1 while a pair of Bᵀ rows is swept over them
L1_ROWS_BYTES = 16 * 2**10


if HAVE_NUMBA:
    from cinav._numba import float_max_min

    _fmax, _fmin = float_max_min()

    # The kernels take Bᵀ, so that each output c_ij is a reduction over k of two contiguous
    # rows, which LLVM vectorises with several accumulators held in registers; a 2×2 block of
    # outputs shares every load twice, so the inner loop does 4 add+max per 4 loads and runs
    # at the add/max throughput rather than at the load/store limit of the row-update loop.
    # Columns are tiled so that one tile of Bᵀ stays in one core's L2 while it sweeps all of
    # A, and the tiles are the chunks of the prange (both cores); within a tile, A goes in
    # blocks of a few rows that stay in L1 while every pair of the tile's Bᵀ rows passes
    # over them, so that both operands of the inner loop come from L1. fastmath lets LLVM reorder
    # the reduction; max and min are exact, so any order gives the numpy twin's numbers. It
    # is safe because every public entry point rejects NaN and infinity first.

    @njit(parallel=True, cache=True, fastmath=True)
    def _matmat_max(a, bt, out, tile, rows):  # pragma: no cover - compiled
        m, kdim = a.shape
        n = bt.shape[0]
        m2 = m - m % 2
        for t in numba.prange((n + tile - 1) // tile):
            j0 = t * tile
            j1 = min(n, j0 + tile)
            j2 = j0 + (j1 - j0) // 2 * 2
            for i0 in range(0, m2, rows):
                i1 = min(m2, i0 + rows)
                for j in range(j0, j2, 2):
                    b0 = bt[j]
                    b1 = bt[j + 1]
                    for i in range(i0, i1, 2):
                        a0 = a[i]
                        a1 = a[i + 1]
                        c00 = a0[0] + b0[0]
                        c01 = a0[0] + b1[0]
                        c10 = a1[0] + b0[0]
                        c11 = a1[0] + b1[0]
                        for k in range(1, kdim):
                            x0 = a0[k]
                            x1 = a1[k]
                            y0 = b0[k]
                            y1 = b1[k]
                            c00 = _fmax(c00, x0 + y0)
                            c01 = _fmax(c01, x0 + y1)
                            c10 = _fmax(c10, x1 + y0)
                            c11 = _fmax(c11, x1 + y1)
                        out[i, j] = c00
                        out[i, j + 1] = c01
                        out[i + 1, j] = c10
                        out[i + 1, j + 1] = c11
                for j in range(j2, j1):
                    b0 = bt[j]
                    for i in range(i0, i1, 2):
                        a0 = a[i]
                        a1 = a[i + 1]
                        c00 = a0[0] + b0[0]
                        c10 = a1[0] + b0[0]
                        for k in range(1, kdim):
                            c00 = _fmax(c00, a0[k] + b0[k])
                            c10 = _fmax(c10, a1[k] + b0[k])
                        out[i, j] = c00
                        out[i + 1, j] = c10
            for i in range(m2, m):
                a0 = a[i]
                for j in range(j0, j1):
                    b0 = bt[j]
                    c00 = a0[0] + b0[0]
                    for k in range(1, kdim):
                        c00 = _fmax(c00, a0[k] + b0[k])
                    out[i, j] = c00

    @njit(parallel=True, cache=True, fastmath=True)
    def _matmat_min(a, bt, out, tile, rows):  # pragma: no cover - compiled
        m, kdim = a.shape
        n = bt.shape[0]
        m2 = m - m % 2
        for t in numba.prange((n + tile - 1) // tile):
            j0 = t * tile
            j1 = min(n, j0 + tile)
            j2 = j0 + (j1 - j0) // 2 * 2
            for i0 in range(0, m2, rows):
                i1 = min(m2, i0 + rows)
                for j in range(j0, j2, 2):
                    b0 = bt[j]
                    b1 = bt[j + 1]
                    for i in range(i0, i1, 2):
                        a0 = a[i]
                        a1 = a[i + 1]
                        c00 = a0[0] + b0[0]
                        c01 = a0[0] + b1[0]
                        c10 = a1[0] + b0[0]
                        c11 = a1[0] + b1[0]
                        for k in range(1, kdim):
                            x0 = a0[k]
                            x1 = a1[k]
                            y0 = b0[k]
                            y1 = b1[k]
                            c00 = _fmin(c00, x0 + y0)
                            c01 = _fmin(c01, x0 + y1)
                            c10 = _fmin(c10, x1 + y0)
                            c11 = _fmin(c11, x1 + y1)
                        out[i, j] = c00
                        out[i, j + 1] = c01
                        out[i + 1, j] = c10
                        out[i + 1, j + 1] = c11
                for j in range(j2, j1):
                    b0 = bt[j]
                    for i in range(i0, i1, 2):
                        a0 = a[i]
                        a1 = a[i + 1]
                        c00 = a0[0] + b0[0]
                        c10 = a1[0] + b0[0]
                        for k in range(1, kdim):
                            c00 = _fmin(c00, a0[k] + b0[k])
                            c10 = _fmin(c10, a1[k] + b0[k])
                        out[i, j] = c00
                        out[i + 1, j] = c10
            for i in range(m2, m):
                a0 = a[i]
                for j in range(j0, j1):
                    b0 = bt[j]
                    c00 = a0[0] + b0[0]
                    for k in range(1, kdim):
                        c00 = _fmin(c00, a0[k] + b0[k])
                    out[i, j] = c00


def column_tile(n: int, kdim: int, itemsize: int, threads: int) -> int:
    """Width (even) of the column tiles of the compiled kernels.

    A tile of Bᵀ (``tile × kdim`` values) fits :data:`L2_TILE_BYTES`, and the number of tiles
    is a multiple of ``threads`` so that both cores get the same share.
    """
    fit = max(2, L2_TILE_BYTES // max(1, kdim * itemsize))
    tiles = -(-n // fit)
    tiles = max(threads, -(-tiles // threads) * threads)
    tile = -(-n // tiles)
    return tile + tile % 2


def row_block(kdim: int, itemsize: int) -> int:
    """Rows of A (even, at least 2) per L1 block of the compiled kernels."""
    return max(2, L1_ROWS_BYTES // max(1, kdim * itemsize) // 2 * 2)


def matmat_numba(a: np.ndarray, b: np.ndarray, mode: str) -> np.ndarray:
    """The compiled twin of :func:`matmat_numpy` (requires numba); ``a``, ``b`` non-empty."""
    if not HAVE_NUMBA:  # pragma: no cover - guarded by the caller
        raise RuntimeError("numba is not installed")
    dtype = np.result_type(a, b)
    a = np.ascontiguousarray(a, dtype=dtype)
    bt = np.ascontiguousarray(b.T, dtype=dtype)
    out = np.empty((a.shape[0], bt.shape[0]), dtype=dtype)
    tile = column_tile(bt.shape[0], a.shape[1], dtype.itemsize, numba.get_num_threads())
    rows = row_block(a.shape[1], dtype.itemsize)
    (_matmat_max if mode == "max" else _matmat_min)(a, bt, out, tile, rows)
    return out
