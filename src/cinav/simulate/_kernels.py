"""The column ray caster of :mod:`cinav.simulate.render`: a numba kernel and its numpy twin.

Both take the same arrays (built by :class:`cinav.simulate.render.Scene`) and write the
same uint8 image; the tests check that they agree. The twins do the same floating-point
operations in the same order (float64, no fastmath, no transcendental function per pixel:
the response curve is a lookup table built once), so they give the same image up to rare
one-grey-level differences.

Per column ``c`` the ray ``o + t·(f + xs_c·r)`` (``f`` forward, ``r`` right, so ``t`` is the
depth along the optical axis) is cut with every full-height segment (walls, columns, doors:
they hide everything behind them) to find the nearest, then with every lower segment
(furniture, posters, lintels, stair risers) nearer than that. The column is painted far to
near: ceiling, full wall and floor first, then the lower hits from the farthest to the
nearest, each over its own rows, so that a couch hides the bottom of the wall behind it.
A 3-tap blur, the camera's response curve and sensor noise (a counter-based hash, so the
same seed gives the same noise in both twins) finish the image.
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

__all__ = ["HAVE_NUMBA", "MAX_HITS", "render_numba", "render_numpy", "splitmix64"]

#: lower (non-full-height) hits kept per column, nearest first
MAX_HITS = 32

# columns of the float segment table
AX, AY, EX, EY, LEN, Z0A, DZ0, Z1A, DZ1, U0, INV_UREP, ZTOP, INV_VREP = range(13)
BRIGHT, SUN_GAIN, SUN_SIDE, NX, NY = range(13, 18)
SEG_COLS = 18
# columns of the integer segment table
TEX, SUN_OFF, SUN_N = range(3)
# columns of the material table (floor and ceiling zones)
M_INVX, M_INVY, M_OFFX, M_OFFY, M_BRIGHT = range(5)
# entries of the per-frame parameter vector
(
    P_OX, P_OY, P_COS, P_SIN, P_FY, P_CY, P_CAMH, P_AMB, P_ATTEN, P_SUNK, P_FLOORSUN,
    P_GSCALE, P_NOISE, P_TMIN, P_BLUR, P_GX0, P_GY0, P_INVCELL, P_LIGHTMAP, P_FACEMIN,
) = range(20)  # fmt: skip
N_PARAMS = 20
# rows of the per-row table
R_FDEPTH, R_FSHADE, R_SHEEN, R_CDEPTH, R_CSHADE = range(5)

_M1 = np.uint64(0x9E3779B97F4A7C15)
_M2 = np.uint64(0xBF58476D1CE4E5B9)
_M3 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S16 = np.uint64(16)
_S32 = np.uint64(32)
_S48 = np.uint64(48)
_F16 = np.uint64(0xFFFF)


def splitmix64(x: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser on a uint64 array (wrapping arithmetic), numpy version."""
    x = np.asarray(x, dtype=np.uint64)
    with np.errstate(over="ignore"):
        x = x + _M1
        x = (x ^ (x >> _S30)) * _M2
        x = (x ^ (x >> _S27)) * _M3
    return x ^ (x >> _S31)


def _noise_numpy(key: np.uint64, n: int) -> np.ndarray:
    """Irwin–Hall(4) noise in [-2, 2] (standard deviation 1/√3) for pixels 0..n-1."""
    with np.errstate(over="ignore"):
        h = splitmix64(np.uint64(key) + np.arange(n, dtype=np.uint64))
    s = (
        (h & _F16).astype(np.float64)
        + ((h >> _S16) & _F16).astype(np.float64)
        + ((h >> _S32) & _F16).astype(np.float64)
        + ((h >> _S48) & _F16).astype(np.float64)
    )
    return s / 65535.0 - 2.0


# --- numpy twin ------------------------------------------------------------------------------


def _intersect_numpy(P, dx, dy, seg):
    """t and s of every (column, segment) pair; t = inf where the ray misses."""
    ox, oy = P[P_OX], P[P_OY]
    ex, ey = seg[None, :, EX], seg[None, :, EY]
    wx = seg[None, :, AX] - ox
    wy = seg[None, :, AY] - oy
    den = dx[:, None] * ey - dy[:, None] * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (wx * ey - wy * ex) / den
        s = (wx * dy[:, None] - wy * dx[:, None]) / den
        ok = (den != 0) & (t > P[P_TMIN]) & (s >= 0) & (s < 1)
    return np.where(ok, t, np.inf), np.where(ok, s, 0.0)


def _texel_numpy(atlas, texinfo, tex, u, v):
    """Nearest texel of texture(s) ``tex`` at repeating coordinates u (columns), v (rows)."""
    off, nr, nc = texinfo[tex, 0], texinfo[tex, 1], texinfo[tex, 2]
    ui = np.minimum(np.floor((u - np.floor(u)) * nc).astype(np.int64), nc - 1)
    vi = np.minimum(np.floor((v - np.floor(v)) * nr).astype(np.int64), nr - 1)
    return atlas[off + vi * nc + ui].astype(np.float64)


def _span_numpy(img, P, rows, dx, dy, inv_norm, t, s, seg, segi, atlas, texinfo, lo_hi, cols):
    """Paint the hits (t, s) of segments ``seg`` on columns ``cols`` over their own rows."""
    H = img.shape[0]
    fy, cy, h = P[P_FY], P[P_CY], P[P_CAMH]
    ox, oy = P[P_OX], P[P_OY]
    z0 = seg[:, Z0A] + seg[:, DZ0] * s
    z1 = seg[:, Z1A] + seg[:, DZ1] * s
    ftop = cy - fy * (z1 - h) / t
    fbot = cy - fy * (z0 - h) / t
    r0 = np.clip(np.ceil(ftop - 0.5), 0, H).astype(np.int64)
    r1 = np.clip(np.ceil(fbot - 0.5), 0, H).astype(np.int64)
    tex = segi[:, TEX]
    off, nr, nc = texinfo[tex, 0], texinfo[tex, 1], texinfo[tex, 2]
    u = (seg[:, U0] + s * seg[:, LEN]) * seg[:, INV_UREP]
    ui = np.minimum(np.floor((u - np.floor(u)) * nc).astype(np.int64), nc - 1)
    facing = (
        P[P_FACEMIN] + (1.0 - P[P_FACEMIN]) * np.abs(seg[:, NX] * dx + seg[:, NY] * dy) * inv_norm
    )
    shade = 1.0 / (1.0 + P[P_ATTEN] * t)
    amb = P[P_AMB] * seg[:, BRIGHT] * facing * shade
    sunb = np.zeros_like(t)
    lo = np.zeros_like(t)
    hi = np.zeros_like(t)
    if P[P_SUNK] > 0:
        n = segi[:, SUN_N]
        side = seg[:, EX] * (oy - seg[:, AY]) - seg[:, EY] * (ox - seg[:, AX])
        lit_face = (n > 0) & (side * seg[:, SUN_SIDE] > 0)
        sunb = np.where(lit_face, P[P_SUNK] * seg[:, SUN_GAIN] * seg[:, BRIGHT], 0.0)
        k = np.minimum(np.floor(s * n).astype(np.int64), np.maximum(n - 1, 0))
        idx = np.where(lit_face, segi[:, SUN_OFF] + k, 0)
        lo = np.where(lit_face, lo_hi[0][idx], 0.0)
        hi = np.where(lit_face, lo_hi[1][idx], 0.0)
    r = rows[:, None]
    z = h + (cy - (r + 0.5)) * t[None, :] / fy
    v = (seg[None, :, ZTOP] - z) * seg[None, :, INV_VREP]
    vi = np.minimum(np.floor((v - np.floor(v)) * nr[None, :]).astype(np.int64), nr[None, :] - 1)
    texel = atlas[off[None, :] + vi * nc[None, :] + ui[None, :]].astype(np.float64)
    lit = ((z >= lo[None, :]) & (z < hi[None, :])).astype(np.float64)
    val = texel * (amb[None, :] + sunb[None, :] * lit)
    inside = (r >= r0[None, :]) & (r < r1[None, :])
    sub = img[:, cols]
    img[:, cols] = np.where(inside, val, sub)
    return r0, r1


def render_numpy(
    P, key, xs, inv_norm, rows_tab, full, fulli, part, parti, atlas, texinfo, sun_lo, sun_hi,
    mats, matsi, fmat, cmat, lmap, lut, out,
):  # fmt: skip
    """Pure-numpy twin of :func:`render_numba` (same arguments, writes ``out``)."""
    H, W = out.shape
    ox, oy, ct, st = P[P_OX], P[P_OY], P[P_COS], P[P_SIN]
    _fy, cy, _h = P[P_FY], P[P_CY], P[P_CAMH]
    dx = ct + xs * st
    dy = st - xs * ct
    img = np.zeros((H, W))
    rows = np.arange(H)
    cols_all = np.arange(W)

    # nearest full-height hit
    if full.shape[0]:
        tf, sf = _intersect_numpy(P, dx, dy, full)
        jf = np.argmin(tf, axis=1)
        tbest = tf[cols_all, jf]
        sbest = sf[cols_all, jf]
    else:
        jf = np.zeros(W, dtype=np.int64)
        tbest = np.full(W, np.inf)
        sbest = np.zeros(W)
    has = np.isfinite(tbest)
    rh = math.ceil(cy - 0.5)
    r0f = np.full(W, rh, dtype=np.int64)
    r1f = np.full(W, rh, dtype=np.int64)
    lo_hi = (sun_lo, sun_hi)
    if has.any():
        c = cols_all[has]
        a, b = _span_numpy(
            img, P, rows, dx[c], dy[c], inv_norm[c], tbest[c], sbest[c], full[jf[c]],
            fulli[jf[c]], atlas, texinfo, lo_hi, c,
        )  # fmt: skip
        r0f[c], r1f[c] = a, b

    # floor and ceiling
    r = rows[:, None]
    gx0, gy0, inv_cell = P[P_GX0], P[P_GY0], P[P_INVCELL]
    gh, gw = fmat.shape
    for which in ("floor", "ceiling"):
        if which == "floor":
            D = rows_tab[R_FDEPTH][:, None]
            mask = r >= r1f[None, :]
            grid = fmat
        else:
            D = rows_tab[R_CDEPTH][:, None]
            mask = r < r0f[None, :]
            grid = cmat
        wx = ox + D * dx[None, :]
        wy = oy + D * dy[None, :]
        with np.errstate(invalid="ignore"):
            ix = np.floor((wx - gx0) * inv_cell)
            iy = np.floor((wy - gy0) * inv_cell)
        inside = mask & (ix >= 0) & (ix < gw) & (iy >= 0) & (iy < gh)
        ixi = np.where(inside, ix, 0).astype(np.int64)
        iyi = np.where(inside, iy, 0).astype(np.int64)
        m = np.where(inside, grid[iyi, ixi], 0 if which == "floor" else 1)
        wxs = np.where(mask, wx, 0.0)
        wys = np.where(mask, wy, 0.0)
        u = (wxs - mats[m, M_OFFX]) * mats[m, M_INVX]
        v = (wys - mats[m, M_OFFY]) * mats[m, M_INVY]
        texel = _texel_numpy(atlas, texinfo, matsi[m], u, v)
        if which == "floor":
            light = P[P_AMB] * mats[m, M_BRIGHT] * rows_tab[R_FSHADE][:, None]
            if P[P_LIGHTMAP] > 0 and P[P_SUNK] > 0:
                gxf = np.clip((wxs - gx0) * inv_cell - 0.5, 0.0, gw - 1.000001)
                gyf = np.clip((wys - gy0) * inv_cell - 0.5, 0.0, gh - 1.000001)
                i0 = np.floor(gxf).astype(np.int64)
                j0 = np.floor(gyf).astype(np.int64)
                ax = gxf - i0
                ay = gyf - j0
                top = (1.0 - ax) * lmap[j0, i0] + ax * lmap[j0, i0 + 1]
                bot = (1.0 - ax) * lmap[j0 + 1, i0] + ax * lmap[j0 + 1, i0 + 1]
                L = (1.0 - ay) * top + ay * bot
                light = light + P[P_SUNK] * P[P_FLOORSUN] * L
            val = texel * light + P[P_AMB] * rows_tab[R_SHEEN][:, None]
        else:
            val = texel * (P[P_AMB] * mats[m, M_BRIGHT] * rows_tab[R_CSHADE][:, None])
        img = np.where(mask, val, img)

    # lower hits, nearer than the full wall, painted far to near
    if part.shape[0]:
        tp, sp = _intersect_numpy(P, dx, dy, part)
        tp = np.where(tp < tbest[:, None], tp, np.inf)
        order = np.argsort(tp, axis=1, kind="stable")[:, :MAX_HITS]
        t_sorted = np.take_along_axis(tp, order, axis=1)
        s_sorted = np.take_along_axis(sp, order, axis=1)
        for k in range(order.shape[1] - 1, -1, -1):
            cols = cols_all[np.isfinite(t_sorted[:, k])]
            if cols.size == 0:
                continue
            j = order[cols, k]
            _span_numpy(
                img, P, rows, dx[cols], dy[cols], inv_norm[cols], t_sorted[cols, k],
                s_sorted[cols, k], part[j], parti[j], atlas, texinfo, lo_hi, cols,
            )  # fmt: skip

    # blur, response curve, noise
    if P[P_BLUR] > 0:
        left = np.concatenate([img[:, :1], img[:, :-1]], axis=1)
        right = np.concatenate([img[:, 1:], img[:, -1:]], axis=1)
        hb = 0.25 * left + 0.5 * img + 0.25 * right
        up = np.concatenate([hb[:1], hb[:-1]], axis=0)
        down = np.concatenate([hb[1:], hb[-1:]], axis=0)
        img = 0.125 * up + 0.75 * hb + 0.125 * down
    n_lut = lut.shape[0]
    idx = np.clip(np.floor(img * P[P_GSCALE]), 0, n_lut - 1).astype(np.int64)
    val = lut[idx]
    if P[P_NOISE] > 0:
        val = val + _noise_numpy(key, H * W).reshape(H, W) * P[P_NOISE]
    out[:] = np.clip(np.floor(val + 0.5), 0, 255).astype(np.uint8)
    return out


# --- numba kernel ----------------------------------------------------------------------------

if HAVE_NUMBA:

    @njit(cache=True, inline="always")
    def _mix(x):  # pragma: no cover - compiled
        x = x + _M1
        x = (x ^ (x >> _S30)) * _M2
        x = (x ^ (x >> _S27)) * _M3
        return x ^ (x >> _S31)

    @njit(cache=True)
    def _span(
        buf, c, P, dx, dy, inv_norm, t, s, seg, segi, j, atlas, texinfo, sun_lo, sun_hi
    ):  # pragma: no cover - compiled
        H = buf.shape[1]
        fy = P[P_FY]
        cy = P[P_CY]
        h = P[P_CAMH]
        z0 = seg[j, Z0A] + seg[j, DZ0] * s
        z1 = seg[j, Z1A] + seg[j, DZ1] * s
        ftop = cy - fy * (z1 - h) / t
        fbot = cy - fy * (z0 - h) / t
        r0 = min(max(math.ceil(ftop - 0.5), 0), H)
        r1 = min(max(math.ceil(fbot - 0.5), 0), H)
        if r1 <= r0:
            return r0, r1
        tex = segi[j, TEX]
        off = texinfo[tex, 0]
        nr = texinfo[tex, 1]
        nc = texinfo[tex, 2]
        u = (seg[j, U0] + s * seg[j, LEN]) * seg[j, INV_UREP]
        ui = min(math.floor((u - math.floor(u)) * nc), nc - 1)
        cos_in = abs(seg[j, NX] * dx + seg[j, NY] * dy)
        facing = P[P_FACEMIN] + (1.0 - P[P_FACEMIN]) * cos_in * inv_norm
        shade = 1.0 / (1.0 + P[P_ATTEN] * t)
        amb = P[P_AMB] * seg[j, BRIGHT] * facing * shade
        sunb = 0.0
        lo = 0.0
        hi = 0.0
        if P[P_SUNK] > 0:
            n = segi[j, SUN_N]
            side = seg[j, EX] * (P[P_OY] - seg[j, AY]) - seg[j, EY] * (P[P_OX] - seg[j, AX])
            if n > 0 and side * seg[j, SUN_SIDE] > 0:
                sunb = P[P_SUNK] * seg[j, SUN_GAIN] * seg[j, BRIGHT]
                k = min(math.floor(s * n), n - 1)
                lo = sun_lo[segi[j, SUN_OFF] + k]
                hi = sun_hi[segi[j, SUN_OFF] + k]
        ztop = seg[j, ZTOP]
        ivr = seg[j, INV_VREP]
        for r in range(r0, r1):
            z = h + (cy - (r + 0.5)) * t / fy
            v = (ztop - z) * ivr
            vi = min(math.floor((v - math.floor(v)) * nr), nr - 1)
            texel = np.float64(atlas[off + vi * nc + ui])
            lit = 1.0 if (z >= lo and z < hi) else 0.0
            buf[c, r] = texel * (amb + sunb * lit)
        return r0, r1

    @njit(parallel=True, cache=True)
    def _render_kernel(
        P, key, xs, inv_norm, rows_tab, full, fulli, part, parti, atlas, texinfo, sun_lo,
        sun_hi, mats, matsi, fmat, cmat, lmap, lut, buf, tmp, hit_t, hit_s, hit_j, out,
    ):  # pragma: no cover - compiled  # fmt: skip
        H, W = out.shape
        ox = P[P_OX]
        oy = P[P_OY]
        ct = P[P_COS]
        st = P[P_SIN]
        cy = P[P_CY]
        tmin = P[P_TMIN]
        gx0 = P[P_GX0]
        gy0 = P[P_GY0]
        inv_cell = P[P_INVCELL]
        gh, gw = fmat.shape
        rh = math.ceil(cy - 0.5)
        use_lm = P[P_LIGHTMAP] > 0 and P[P_SUNK] > 0
        nfull = full.shape[0]
        npart = part.shape[0]
        for c in numba.prange(W):
            dx = ct + xs[c] * st
            dy = st - xs[c] * ct
            # nearest full-height hit
            tbest = np.inf
            sbest = 0.0
            jbest = -1
            for j in range(nfull):
                ex = full[j, EX]
                ey = full[j, EY]
                den = dx * ey - dy * ex
                if den == 0:
                    continue
                wx = full[j, AX] - ox
                wy = full[j, AY] - oy
                t = (wx * ey - wy * ex) / den
                if not (t > tmin) or t >= tbest:
                    continue
                s = (wx * dy - wy * dx) / den
                if s < 0 or s >= 1:
                    continue
                tbest = t
                sbest = s
                jbest = j
            r0 = rh
            r1 = rh
            if jbest >= 0:
                r0, r1 = _span(
                    buf, c, P, dx, dy, inv_norm[c], tbest, sbest, full, fulli, jbest, atlas,
                    texinfo, sun_lo, sun_hi,
                )  # fmt: skip
            # ceiling rows [0, r0) and floor rows [r1, H)
            for r in range(0, H):
                if r >= r0 and r < r1:
                    continue
                is_floor = r >= r1
                if is_floor:
                    D = rows_tab[R_FDEPTH, r]
                else:
                    D = rows_tab[R_CDEPTH, r]
                wx = ox + D * dx
                wy = oy + D * dy
                ix = math.floor((wx - gx0) * inv_cell)
                iy = math.floor((wy - gy0) * inv_cell)
                if ix >= 0 and ix < gw and iy >= 0 and iy < gh:
                    m = fmat[iy, ix] if is_floor else cmat[iy, ix]
                else:
                    m = 0 if is_floor else 1
                tex = matsi[m]
                off = texinfo[tex, 0]
                nr = texinfo[tex, 1]
                nc = texinfo[tex, 2]
                u = (wx - mats[m, M_OFFX]) * mats[m, M_INVX]
                v = (wy - mats[m, M_OFFY]) * mats[m, M_INVY]
                ui = min(math.floor((u - math.floor(u)) * nc), nc - 1)
                vi = min(math.floor((v - math.floor(v)) * nr), nr - 1)
                texel = np.float64(atlas[off + vi * nc + ui])
                if is_floor:
                    light = P[P_AMB] * mats[m, M_BRIGHT] * rows_tab[R_FSHADE, r]
                    if use_lm:
                        gxf = min(max((wx - gx0) * inv_cell - 0.5, 0.0), gw - 1.000001)
                        gyf = min(max((wy - gy0) * inv_cell - 0.5, 0.0), gh - 1.000001)
                        i0 = math.floor(gxf)
                        j0 = math.floor(gyf)
                        ax = gxf - i0
                        ay = gyf - j0
                        top = (1.0 - ax) * lmap[j0, i0] + ax * lmap[j0, i0 + 1]
                        bot = (1.0 - ax) * lmap[j0 + 1, i0] + ax * lmap[j0 + 1, i0 + 1]
                        L = (1.0 - ay) * top + ay * bot
                        light = light + P[P_SUNK] * P[P_FLOORSUN] * L
                    buf[c, r] = texel * light + P[P_AMB] * rows_tab[R_SHEEN, r]
                else:
                    buf[c, r] = texel * (P[P_AMB] * mats[m, M_BRIGHT] * rows_tab[R_CSHADE, r])
            # lower hits nearer than the full wall, kept sorted nearest first
            nh = 0
            for j in range(npart):
                ex = part[j, EX]
                ey = part[j, EY]
                den = dx * ey - dy * ex
                if den == 0:
                    continue
                wx = part[j, AX] - ox
                wy = part[j, AY] - oy
                t = (wx * ey - wy * ex) / den
                if not (t > tmin) or t >= tbest:
                    continue
                s = (wx * dy - wy * dx) / den
                if s < 0 or s >= 1:
                    continue
                if nh == MAX_HITS and t >= hit_t[c, MAX_HITS - 1]:
                    continue
                p = nh if nh < MAX_HITS else MAX_HITS - 1
                while p > 0 and hit_t[c, p - 1] > t:
                    hit_t[c, p] = hit_t[c, p - 1]
                    hit_s[c, p] = hit_s[c, p - 1]
                    hit_j[c, p] = hit_j[c, p - 1]
                    p -= 1
                hit_t[c, p] = t
                hit_s[c, p] = s
                hit_j[c, p] = j
                if nh < MAX_HITS:
                    nh += 1
            for k in range(nh - 1, -1, -1):
                _span(
                    buf, c, P, dx, dy, inv_norm[c], hit_t[c, k], hit_s[c, k], part, parti,
                    hit_j[c, k], atlas, texinfo, sun_lo, sun_hi,
                )  # fmt: skip

        blur = P[P_BLUR] > 0
        for r in numba.prange(H):
            for c in range(W):
                if blur:
                    cl = c - 1 if c > 0 else 0
                    cr = c + 1 if c < W - 1 else W - 1
                    tmp[r, c] = 0.25 * buf[cl, r] + 0.5 * buf[c, r] + 0.25 * buf[cr, r]
                else:
                    tmp[r, c] = buf[c, r]
        n_lut = lut.shape[0]
        gscale = P[P_GSCALE]
        amp = P[P_NOISE]
        for r in numba.prange(H):
            ru = r - 1 if r > 0 else 0
            rd = r + 1 if r < H - 1 else H - 1
            for c in range(W):
                if blur:
                    x = 0.125 * tmp[ru, c] + 0.75 * tmp[r, c] + 0.125 * tmp[rd, c]
                else:
                    x = tmp[r, c]
                i = min(max(math.floor(x * gscale), 0), n_lut - 1)
                val = lut[i]
                if amp > 0:
                    hsh = _mix(key + np.uint64(r * W + c))
                    ssum = (
                        np.float64(hsh & _F16)
                        + np.float64((hsh >> _S16) & _F16)
                        + np.float64((hsh >> _S32) & _F16)
                        + np.float64((hsh >> _S48) & _F16)
                    )
                    val = val + (ssum / 65535.0 - 2.0) * amp
                q = math.floor(val + 0.5)
                out[r, c] = min(max(q, 0), 255)


def render_numba(
    P, key, xs, inv_norm, rows_tab, full, fulli, part, parti, atlas, texinfo, sun_lo, sun_hi,
    mats, matsi, fmat, cmat, lmap, lut, out, scratch,
):  # fmt: skip
    """The compiled twin of :func:`render_numpy` (requires numba).

    ``scratch`` holds work buffers: ``buf`` (W, H) and ``tmp`` (H, W) float64, and the
    per-column hit lists ``hit_t``, ``hit_s`` (W, MAX_HITS) float64, ``hit_j`` int64.
    """
    if not HAVE_NUMBA:  # pragma: no cover - guarded by the caller
        raise RuntimeError("numba is not installed")
    _render_kernel(
        P, np.uint64(key), xs, inv_norm, rows_tab, full, fulli, part, parti, atlas, texinfo,
        sun_lo, sun_hi, mats, matsi, fmat, cmat, lmap, lut, scratch["buf"], scratch["tmp"],
        scratch["hit_t"], scratch["hit_s"], scratch["hit_j"], out,
    )  # fmt: skip
    return out
