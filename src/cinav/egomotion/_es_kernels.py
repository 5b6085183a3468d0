"""numba kernels of chapter 3: the ES generation loop with an exact grid nearest-neighbour
search (:mod:`cinav.egomotion.evolution_strategy`) and the Neural Gas rank updates
(:mod:`cinav.egomotion.neural_gas`).

The entry kernels release the GIL (``nogil``): :func:`cinav.egomotion.pipeline.run_egomotion`
fits the next frame's codebook in a thread while the ES registers the current one.

Each kernel has a numpy twin in the module that calls it, doing the same floating-point
operations in the same order; the tests check that the twins agree. Random numbers are never
drawn here: the callers draw them with the numpy Generator and pass them in, so both twins
consume the same stream.

The nearest-neighbour search is exact: a uniform grid over the target points (CSR layout,
points sorted by cell); a query inside a cell with a candidate list scans that list (the
points that can be nearest to any point of the cell), any other query does a ring search
around its cell that stops once no unvisited cell can hold a nearer point (see
:func:`build_grid`).
"""

from __future__ import annotations

import math

import numpy as np

try:  # numba is an optional extra
    import numba

    from cinav._numba import njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised when the extra is absent
    numba = None  # type: ignore[assignment]
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "Grid", "build_grid"]

#: largest number of grid cells (the CSR start array is int64: 16 MB at most)
MAX_CELLS = 1 << 21
#: cells per target point at most: finer grids only add empty cells and rings to search
CELLS_PER_POINT = 8
#: aimed-at mean number of target points per occupied cell
OCCUPANCY = 1.0


#: most candidates stored for one cell; a cell with more uses the ring search
CAP = 48
#: candidate lists are built for grids of at most this many cells
MAX_LIST_CELLS = 1 << 17


class Grid:
    """A uniform grid over ``(m, 3)`` points: ``lo`` (3,), ``inv_h``, ``h``, ``dims`` (3,)
    int64, ``start`` (n_cells + 1,) int64 and ``pts`` (m, 3), the points sorted by cell;
    ``cbeg``, ``cend`` (n_cells,) and ``cpts`` (total, 3): per cell the points that can be
    nearest to a query inside it (``cbeg = -1``: none stored, ring search)."""

    def __init__(self, lo, h, dims, start, pts, cbeg=None, cend=None, cpts=None):
        self.lo, self.h, self.inv_h, self.dims, self.start, self.pts = (
            lo, float(h), 1.0 / float(h), dims, start, pts,
        )  # fmt: skip
        empty = np.zeros(0, dtype=np.int64)
        self.cbeg = empty if cbeg is None else cbeg
        self.cend = empty if cend is None else cend
        self.cpts = np.zeros((0, 3)) if cpts is None else cpts

    @property
    def args(self) -> tuple:
        """The arrays the kernels take, in their order."""
        return (self.lo, self.h, self.inv_h, self.dims, self.start, self.pts, self.cbeg,
                self.cend, self.cpts)  # fmt: skip


def _cells(pts: np.ndarray, lo: np.ndarray, h: float, dims: np.ndarray) -> np.ndarray:
    idx = np.floor((pts - lo) / h).astype(np.int64)
    idx = np.clip(idx, 0, dims - 1)
    return idx[:, 0] + dims[0] * (idx[:, 1] + dims[1] * idx[:, 2])


def _dims(ext: np.ndarray, h: float) -> np.ndarray:
    return np.maximum(1, np.floor(ext / h).astype(np.int64) + 1)


def build_grid(points: np.ndarray, *, lists: bool = True) -> Grid:
    """Grid over ``points`` (m, 2) or (m, 3) (2-D points get z = 0).

    The cell size starts at the value that gives one point per cell for points filling
    their bounding box, then shrinks (at most four times) until the occupied cells hold
    about :data:`OCCUPANCY` points each: walls and floors are surfaces or lines, not
    volumes, so most cells stay empty. The number of cells is capped at
    ``max(4096, CELLS_PER_POINT · m)`` and :data:`MAX_CELLS`: dense points on a line would
    otherwise get cells much smaller than the query distances.

    With ``lists`` (and numba, and at most :data:`MAX_LIST_CELLS` cells) every cell near
    the points also gets its candidate list: with ``d`` the distance from the cell's centre
    to its nearest point and ``r`` the cell's half-diagonal, any query in the cell has its
    nearest point within ``u = d + r``, so only the points within ``u`` of the cell can be
    nearest. Lists longer than :data:`CAP` are not kept.
    """
    p = np.zeros((len(points), 3))
    p[:, : points.shape[1]] = points
    m = len(p)
    lo = p.min(0)
    ext = p.max(0) - lo
    active = ext > 0
    if not active.any():
        h = 1.0
    else:
        k = int(active.sum())
        h = float((np.prod(ext[active]) / m) ** (1.0 / k))
        h = max(h, float(ext[active].max()) / 1e6)
        limit = min(MAX_CELLS, max(4096, CELLS_PER_POINT * m))
        for _ in range(4):
            if np.prod(_dims(ext, h).astype(float)) > limit / 2:
                break
            occ = m / len(np.unique(_cells(p, lo, h, _dims(ext, h))))
            if occ <= 1.5 * OCCUPANCY:
                break
            h *= max(0.25, math.sqrt(OCCUPANCY / occ))
        while np.prod(_dims(ext, h).astype(float)) > limit:
            h *= 1.25
    dims = _dims(ext, h)
    cell = _cells(p, lo, h, dims)
    order = np.argsort(cell, kind="stable")
    counts = np.bincount(cell, minlength=int(np.prod(dims)))
    start = np.zeros(len(counts) + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    pts = np.ascontiguousarray(p[order])
    if not (lists and HAVE_NUMBA and len(counts) <= MAX_LIST_CELLS):
        return Grid(lo, h, dims, start, pts)
    cbeg, cend, idx = _candidates(lo, float(h), dims, start, pts, CAP, 3)
    return Grid(lo, h, dims, start, pts, cbeg, cend, np.ascontiguousarray(pts[idx]))


if HAVE_NUMBA:

    @njit(cache=True, inline="always")
    def _scan_cell(c, start, pts, qx, qy, qz, best, bi):  # pragma: no cover - compiled
        for j in range(start[c], start[c + 1]):
            dx = qx - pts[j, 0]
            dy = qy - pts[j, 1]
            dz = qz - pts[j, 2]
            d = dx * dx + dy * dy + dz * dz
            if d < best:
                best = d
                bi = j
        return best, bi

    @njit(cache=True, inline="always")
    def _gap(q, i, lo, h):  # pragma: no cover - compiled
        # distance along one axis from coordinate q to cell i's slab
        a = lo + i * h
        if q < a:
            return a - q
        b = a + h
        if q > b:
            return q - b
        return 0.0

    @njit(cache=True)
    def nn_dist(qx, qy, qz, lo, h, inv_h, dims, start, pts, cbeg, cend, cpts, hint):
        # pragma: no cover - compiled
        """Exact squared Euclidean distance from ``(qx, qy, qz)`` to the nearest grid point
        and (on the ring-search path) that point's index, starting from the guess ``hint``.

        A query inside a cell that has a candidate list (``cbeg[c] >= 0``) scans only that
        list (:func:`build_candidates`); any other query does the ring search."""
        nx, ny, nz = dims[0], dims[1], dims[2]
        fx = (qx - lo[0]) * inv_h
        fy = (qy - lo[1]) * inv_h
        fz = (qz - lo[2]) * inv_h
        if cbeg.shape[0] > 0 and fx >= 0.0 and fy >= 0.0 and fz >= 0.0:
            jx, jy, jz = int(fx), int(fy), int(fz)
            inside = jx < nx and jy < ny and jz < nz
            if inside and (nz > 1 or fz == 0.0) and (ny > 1 or fy == 0.0) and (nx > 1 or fx == 0.0):
                c = jx + nx * (jy + ny * jz)
                b = cbeg[c]
                if b >= 0:
                    best = np.inf
                    for j in range(b, cend[c]):
                        dx = qx - cpts[j, 0]
                        dy = qy - cpts[j, 1]
                        dz = qz - cpts[j, 2]
                        d = dx * dx + dy * dy + dz * dz
                        if d < best:
                            best = d
                    return best, hint
        ix = min(max(math.floor(fx), 0), nx - 1)
        iy = min(max(math.floor(fy), 0), ny - 1)
        iz = min(max(math.floor(fz), 0), nz - 1)
        # distance from the query to its own cell's faces, on the axes that have neighbours
        margin = np.inf
        if nx > 1:
            margin = min(margin, max(0.0, min(fx - ix, ix + 1 - fx)) * h)
        if ny > 1:
            margin = min(margin, max(0.0, min(fy - iy, iy + 1 - fy)) * h)
        if nz > 1:
            margin = min(margin, max(0.0, min(fz - iz, iz + 1 - fz)) * h)
        rmax = max(ix, nx - 1 - ix, iy, ny - 1 - iy, iz, nz - 1 - iz)
        dx = qx - pts[hint, 0]
        dy = qy - pts[hint, 1]
        dz = qz - pts[hint, 2]
        best = dx * dx + dy * dy + dz * dz
        bi = hint
        best, bi = _scan_cell(ix + nx * (iy + ny * iz), start, pts, qx, qy, qz, best, bi)
        r = 0
        # every cell of ring r + 1 or beyond is at least r·h + margin away
        while not (best <= (r * h + margin) ** 2 or r >= rmax):
            r += 1
            for z in range(max(iz - r, 0), min(iz + r, nz - 1) + 1):
                zring = z == iz - r or z == iz + r
                gz = _gap(qz, z, lo[2], h)
                gz2 = gz * gz
                if gz2 >= best:
                    continue
                for y in range(max(iy - r, 0), min(iy + r, ny - 1) + 1):
                    gy = _gap(qy, y, lo[1], h)
                    gyz = gz2 + gy * gy
                    if gyz >= best:
                        continue
                    base = nx * (y + ny * z)
                    full = zring or y == iy - r or y == iy + r
                    x = max(ix - r, 0)
                    xend = min(ix + r, nx - 1)
                    while x <= xend:
                        gx = _gap(qx, x, lo[0], h)
                        if gyz + gx * gx < best:
                            best, bi = _scan_cell(base + x, start, pts, qx, qy, qz, best, bi)
                        if full or x != ix - r:
                            x += 1
                        else:
                            x = ix + r
        return best, bi

    @njit(cache=True)
    def _candidates(lo, h, dims, start, pts, cap, rings):  # pragma: no cover - compiled
        nx, ny, nz = dims[0], dims[1], dims[2]
        ncell = nx * ny * nz
        cbeg = np.full(ncell, -1, dtype=np.int64)
        cend = np.zeros(ncell, dtype=np.int64)
        tmp = np.empty(cap, dtype=np.int64)
        out = np.empty(min(ncell * cap, 1 << 22), dtype=np.int64)
        used = 0
        hw = np.empty(3)
        bl = np.empty(3)
        ce = np.empty(3)
        for iz in range(nz):
            for iy in range(ny):
                for ix in range(nx):
                    ii = (ix, iy, iz)
                    hd2 = 0.0
                    for a in range(3):
                        # axes with one cell hold every point at lo: a flat box there
                        w = 0.5 * h if dims[a] > 1 else 0.0
                        hw[a] = w
                        bl[a] = lo[a] + ii[a] * h
                        ce[a] = bl[a] + w
                        hd2 += w * w
                    hd = math.sqrt(hd2)
                    # nearest point to the centre, within `rings` rings (exact if found)
                    best = np.inf
                    for r in range(rings + 1):
                        for z in range(max(iz - r, 0), min(iz + r, nz - 1) + 1):
                            for y in range(max(iy - r, 0), min(iy + r, ny - 1) + 1):
                                for x in range(max(ix - r, 0), min(ix + r, nx - 1) + 1):
                                    if max(abs(x - ix), abs(y - iy), abs(z - iz)) != r:
                                        continue
                                    c = x + nx * (y + ny * z)
                                    best = _scan_cell(c, start, pts, ce[0], ce[1], ce[2],
                                                      best, 0)[0]  # fmt: skip
                        if best <= (r * h + 0.5 * h) ** 2:
                            break
                    if not best <= (rings * h + 0.5 * h) ** 2:
                        continue
                    # any query in the box has its nearest point within u; candidates are
                    # the points within u of the box, all within u + hd of the centre
                    u = math.sqrt(best) + hd
                    reach = math.ceil((u + hd) / h) + 1
                    n = 0
                    for z in range(max(iz - reach, 0), min(iz + reach, nz - 1) + 1):
                        for y in range(max(iy - reach, 0), min(iy + reach, ny - 1) + 1):
                            for x in range(max(ix - reach, 0), min(ix + reach, nx - 1) + 1):
                                c = x + nx * (y + ny * z)
                                for j in range(start[c], start[c + 1]):
                                    g2 = 0.0
                                    for a in range(3):
                                        e = abs(pts[j, a] - ce[a]) - hw[a]
                                        if e > 0.0:
                                            g2 += e * e
                                    if g2 <= u * u * (1.0 + 1e-12) + 1e-12:
                                        if n < cap:
                                            tmp[n] = j
                                        n += 1
                    if n > cap or used + n > out.shape[0]:
                        continue
                    c0 = ix + nx * (iy + ny * iz)
                    cbeg[c0] = used
                    for t in range(n):
                        out[used + t] = tmp[t]
                    used += n
                    cend[c0] = used
        return cbeg, cend, out[:used].copy()

    @njit(cache=True)
    def _rotation(h, dof, rot):  # pragma: no cover - compiled
        if dof == 3:
            c = math.cos(h[2])
            s = math.sin(h[2])
            rot[0, 0] = c
            rot[0, 1] = -s
            rot[0, 2] = 0.0
            rot[1, 0] = s
            rot[1, 1] = c
            rot[1, 2] = 0.0
            rot[2, 0] = 0.0
            rot[2, 1] = 0.0
            rot[2, 2] = 1.0
        else:
            ca, sa = math.cos(h[3]), math.sin(h[3])
            cb, sb = math.cos(h[4]), math.sin(h[4])
            cc, sc = math.cos(h[5]), math.sin(h[5])
            # R = Rz(yaw) · Ry(pitch) · Rx(roll): scipy's extrinsic "xyz"
            rot[0, 0] = cc * cb
            rot[0, 1] = cc * sb * sa - sc * ca
            rot[0, 2] = cc * sb * ca + sc * sa
            rot[1, 0] = sc * cb
            rot[1, 1] = sc * sb * sa + cc * ca
            rot[1, 2] = sc * sb * ca - cc * sa
            rot[2, 0] = -sb
            rot[2, 1] = cb * sa
            rot[2, 2] = cb * ca

    @njit(cache=True)
    def _fitness_one(src, d, h, dof, use_median, lo, gh, inv_h, dims, start, pts, cbeg, cend,
                     cpts, rot, buf, hints):  # pragma: no cover - compiled  # fmt: skip
        _rotation(h, dof, rot)
        tz = h[2] if dof == 6 else 0.0
        nx, ny, nz = dims[0], dims[1], dims[2]
        ncb = cbeg.shape[0]
        c = 0
        for i in range(src.shape[0]):
            x, y, z = src[i, 0], src[i, 1], src[i, 2]
            if dof == 3:
                qx = rot[0, 0] * x + rot[0, 1] * y + h[0]
                qy = rot[1, 0] * x + rot[1, 1] * y + h[1]
                qz = z
            else:
                qx = rot[0, 0] * x + rot[0, 1] * y + rot[0, 2] * z + h[0]
                qy = rot[1, 0] * x + rot[1, 1] * y + rot[1, 2] * z + h[1]
                qz = rot[2, 0] * x + rot[2, 1] * y + rot[2, 2] * z + tz
            # the candidate-list path, inline: most queries end here
            fx = (qx - lo[0]) * inv_h
            fy = (qy - lo[1]) * inv_h
            fz = (qz - lo[2]) * inv_h
            b = -1
            if ncb > 0 and fx >= 0.0 and fy >= 0.0 and fz >= 0.0:
                jx, jy, jz = int(fx), int(fy), int(fz)
                inside = jx < nx and jy < ny and jz < nz
                # an axis with one cell has flat lists (every point at lo on that axis)
                flat_ok = (nx > 1 or fx == 0.0) and (ny > 1 or fy == 0.0) and (nz > 1 or fz == 0.0)
                if inside and flat_ok:
                    c = jx + nx * (jy + ny * jz)
                    b = cbeg[c]
            if b >= 0:
                best = np.inf
                for j in range(b, cend[c]):
                    dx = qx - cpts[j, 0]
                    dy = qy - cpts[j, 1]
                    dz = qz - cpts[j, 2]
                    dd = dx * dx + dy * dy + dz * dz
                    if dd < best:
                        best = dd
                buf[i] = math.sqrt(best)
                continue
            d2, hints[i] = nn_dist(
                qx, qy, qz, lo, gh, inv_h, dims, start, pts, cbeg, cend, cpts, hints[i]
            )
            buf[i] = math.sqrt(d2)
        if use_median:
            return np.median(buf)
        return np.mean(buf)

    @njit(cache=True, nogil=True)
    def fitness_batch(src, d, hs, dof, use_median, lo, gh, inv_h, dims, start, pts, cbeg, cend,
                      cpts):  # fmt: skip
        # pragma: no cover - compiled
        """Fitness of each row of ``hs`` (P, dof); ``src`` is (n, 3) (z = 0 for 2-D)."""
        out = np.empty(hs.shape[0])
        rot = np.empty((3, 3))
        buf = np.empty(src.shape[0])
        hints = np.zeros(src.shape[0], dtype=np.int64)
        for p in range(hs.shape[0]):
            out[p] = _fitness_one(
                src, d, hs[p], dof, use_median, lo, gh, inv_h, dims, start, pts, cbeg, cend,
                cpts, rot, buf, hints,
            )  # fmt: skip
        return out

    @njit(cache=True)
    def _converged(parents, dof, delta, theta_tol):  # pragma: no cover - compiled
        nt = 2 if dof == 3 else 3
        mu = parents.shape[0]
        span2 = 0.0
        for i in range(mu):
            for j in range(i + 1, mu):
                s = 0.0
                for k in range(nt):
                    e = parents[i, k] - parents[j, k]
                    s += e * e
                span2 = max(span2, s)
        if not math.sqrt(span2) < delta:
            return False
        for k in range(nt, dof):
            lo_ = parents[0, k]
            hi_ = parents[0, k]
            for i in range(1, mu):
                lo_ = min(lo_, parents[i, k])
                hi_ = max(hi_, parents[i, k])
            if hi_ - lo_ > theta_tol:
                return False
        return True

    @njit(cache=True, nogil=True)
    def run_generations(
        src, d, parents, pfit, first, offs, noise, sig, dof, use_median, delta, theta_tol,
        lo, gh, inv_h, dims, start, pts, cbeg, cend, cpts, history, h0,
    ):  # pragma: no cover - compiled  # fmt: skip
        """Up to ``len(first)`` generations in place on ``parents``/``pfit``; writes the best
        fitness of each into ``history[h0 + g]``. Returns (generations run, converged)."""
        mu = parents.shape[0]
        nc = first.shape[1]
        lam = 2 * nc
        children = np.empty((lam, dof))
        allpop = np.empty((mu + lam, dof))
        allfit = np.empty(mu + lam)
        rot = np.empty((3, 3))
        buf = np.empty(src.shape[0])
        hints = np.zeros(src.shape[0], dtype=np.int64)
        for g in range(first.shape[0]):
            for c in range(nc):
                a = first[g, c]
                b = (a + offs[g, c]) % mu
                for k in range(dof):
                    # figure 3.7 generalised: even traits from the first parent, odd from
                    # the second (o1), and the complement (o2)
                    if k % 2 == 0:
                        t1, t2 = parents[a, k], parents[b, k]
                    else:
                        t1, t2 = parents[b, k], parents[a, k]
                    children[c, k] = t1 + noise[g, c, k] * sig[k]
                    children[nc + c, k] = t2 + noise[g, nc + c, k] * sig[k]
            for i in range(mu):
                allpop[i] = parents[i]
                allfit[i] = pfit[i]
            for c in range(lam):
                allpop[mu + c] = children[c]
                allfit[mu + c] = _fitness_one(
                    src, d, children[c], dof, use_median, lo, gh, inv_h, dims, start, pts,
                    cbeg, cend, cpts, rot, buf, hints,
                )  # fmt: skip
            order = np.argsort(allfit, kind="mergesort")
            for i in range(mu):
                parents[i] = allpop[order[i]]
                pfit[i] = allfit[order[i]]
            history[h0 + g] = pfit[0]
            if _converged(parents, dof, delta, theta_tol):
                return g + 1, True
        return first.shape[0], False

    @njit(cache=True)
    def _nearest(d2, kmax, order):  # pragma: no cover - compiled
        """Indices of the ``kmax`` nearest codevectors (nearest first) into ``order``;
        returns how many were written."""
        k = d2.shape[0]
        if kmax >= k // 4:
            idx = np.argsort(d2, kind="mergesort")
            kk = min(kmax, k)
            for r in range(kk):
                order[r] = idx[r]
        else:
            # insertion into a sorted buffer of the kmax smallest; strict < keeps the
            # earlier index first on ties, as a stable sort does
            kk = 0
            for i in range(k):
                v = d2[i]
                if kk == kmax and not v < d2[order[kk - 1]]:
                    continue
                j = kk if kk < kmax else kmax - 1
                while j > 0 and v < d2[order[j - 1]]:
                    order[j] = order[j - 1]
                    j -= 1
                order[j] = i
                if kk < kmax:
                    kk += 1
        return kk

    @njit(cache=True, nogil=True)
    def ng_batch(x, w, lams, kmaxs):  # pragma: no cover - compiled
        """Batch Neural Gas epochs in place on ``w``; ranks beyond ``kmaxs[e]`` get weight 0."""
        n, dim = x.shape
        k = w.shape[0]
        order = np.empty(k, dtype=np.int64)
        wts = np.empty(k)
        d2 = np.empty(k)
        num = np.empty((k, dim))
        den = np.empty(k)
        for e in range(lams.shape[0]):
            num[:] = 0.0
            den[:] = 0.0
            for r in range(k):
                wts[r] = math.exp(-r / lams[e])
            for s in range(n):
                for i in range(k):
                    acc = 0.0
                    for j in range(dim):
                        t = x[s, j] - w[i, j]
                        acc += t * t
                    d2[i] = acc
                kk = _nearest(d2, kmaxs[e], order)
                for r in range(kk):
                    i = order[r]
                    hw = wts[r]
                    den[i] += hw
                    for j in range(dim):
                        num[i, j] += hw * x[s, j]
            for i in range(k):
                if den[i] > 1e-300:
                    for j in range(dim):
                        w[i, j] = num[i, j] / den[i]
        return w

    @njit(cache=True, nogil=True)
    def ng_online(x, w, order_idx, e_t, l_t):  # pragma: no cover - compiled
        """Online Neural Gas (eq. B.5) in place on ``w``: sample ``x[order_idx[t]]`` at step t."""
        k, dim = w.shape
        d2 = np.empty(k)
        diff = np.empty((k, dim))
        for t in range(order_idx.shape[0]):
            v = x[order_idx[t]]
            for i in range(k):
                acc = 0.0
                for j in range(dim):
                    dd = v[j] - w[i, j]
                    diff[i, j] = dd
                    acc += dd * dd
                d2[i] = acc
            idx = np.argsort(d2, kind="mergesort")
            for r in range(k):
                i = idx[r]
                f = e_t[t] * math.exp(-r / l_t[t])
                for j in range(dim):
                    w[i, j] += f * diff[i, j]
        return w
