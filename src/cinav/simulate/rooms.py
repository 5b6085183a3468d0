"""3-D rooms 125 and 126 of the FISS (thesis appendix E.1) and a ray–rectangle caster.

E.1: "Both rooms are of rectangular plan, measuring 88 and 119 m², respectively. One of the
walls in both rooms is composed of windows with radiators below (east wall in room 125 and
west wall in room 126). There are projecting columns in east wall in room 125 and in both
longitudinal walls in room 126. In the north-western corner of room 125 there are piled
several furnishings up to the middle of the room in wide and up to first column lengthwise.
In room 126 there is also piled furnishings against the eastern wall between first and
second columns, projecting up to 1.5 m from the wall."

Our reading (figure E.1 is not available): x east, y north, metres, floor at z = 0, 3 m
ceilings; room 125 is 8 × 11 m, room 126 8.5 × 14 m, long side north–south; columns
0.4 m wide projecting 0.3 m, spaced evenly (two in room 125, three per wall in room 126,
counted from the north); windows 0.9–2.6 m high over the whole wall, glass reflectivity 0.05
and specular, radiators 0.2–0.8 m high, 0.1 m deep below them; furniture piles as boxes of
1.0–1.6 m. ``empty`` is room 125's box without windows, columns or furniture.

:func:`cast` intersects rays with every rectangle and keeps the nearest hit: a numba kernel
(parallel over rays) and its numpy twin (vectorised over rays, looping over rectangles),
tested equal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cinav.errors import ConfigError

try:  # numba is an optional extra
    import numba

    from cinav._numba import njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    numba = None  # type: ignore[assignment]
    HAVE_NUMBA = False

__all__ = ["HAVE_NUMBA", "ROOMS", "CastResult", "Rect", "Room", "cast", "room"]

# rectangle table columns: corner p0, edges u, v, unit normal n, 1/|u|², 1/|v|², reflectivity,
# specular flag
P0, U, V, N = 0, 3, 6, 9
INV_UU, INV_VV, REFL, SPEC = 12, 13, 14, 15
RECT_COLS = 16


@dataclass(frozen=True)
class Rect:
    """A planar rectangle p0 + a·u + b·v, a, b ∈ [0, 1] (metres)."""

    p0: tuple[float, float, float]
    u: tuple[float, float, float]
    v: tuple[float, float, float]
    reflectivity: float = 0.6
    specular: bool = False


@dataclass
class Room:
    """A room as planar rectangles, with its plan size (metres)."""

    name: str
    width_m: float  # x, west → east
    length_m: float  # y, south → north
    height_m: float
    rects: list[Rect]
    obstacles: list[tuple[float, float, float, float]]  # plan boxes (x0, x1, y0, y1)

    @property
    def area_m2(self) -> float:
        return self.width_m * self.length_m

    def table(self) -> np.ndarray:
        """(M, RECT_COLS) float64 table the caster takes."""
        t = np.zeros((len(self.rects), RECT_COLS))
        for i, r in enumerate(self.rects):
            p0, u, v = (np.asarray(a, dtype=float) for a in (r.p0, r.u, r.v))
            n = np.cross(u, v)
            t[i, P0 : P0 + 3], t[i, U : U + 3], t[i, V : V + 3] = p0, u, v
            t[i, N : N + 3] = n / np.linalg.norm(n)
            t[i, INV_UU], t[i, INV_VV] = 1.0 / (u @ u), 1.0 / (v @ v)
            t[i, REFL], t[i, SPEC] = r.reflectivity, float(r.specular)
        return t


def _box(x0, x1, y0, y1, z0, z1, refl) -> list[Rect]:
    """The five visible faces of an axis-aligned box (no bottom)."""
    dx, dy, dz = x1 - x0, y1 - y0, z1 - z0
    return [
        Rect((x0, y0, z1), (dx, 0, 0), (0, dy, 0), refl),  # top
        Rect((x0, y0, z0), (dx, 0, 0), (0, 0, dz), refl),  # south
        Rect((x0, y1, z0), (dx, 0, 0), (0, 0, dz), refl),  # north
        Rect((x0, y0, z0), (0, dy, 0), (0, 0, dz), refl),  # west
        Rect((x1, y0, z0), (0, dy, 0), (0, 0, dz), refl),  # east
    ]


def _shell(w, ln, h) -> list[Rect]:
    return [
        Rect((0, 0, 0), (w, 0, 0), (0, ln, 0), 0.35),  # floor
        Rect((0, 0, h), (w, 0, 0), (0, ln, 0), 0.7),  # ceiling
        Rect((0, 0, 0), (w, 0, 0), (0, 0, h), 0.65),  # south wall
        Rect((0, ln, 0), (w, 0, 0), (0, 0, h), 0.65),  # north wall
    ]


def _side_wall(x, ln, h, windows: bool) -> list[Rect]:
    if not windows:
        return [Rect((x, 0, 0), (0, ln, 0), (0, 0, h), 0.65)]
    inward = 1.0 if x == 0 else -1.0
    rad = 0.1 * inward
    xr = x + rad
    return [
        Rect((x, 0, 0), (0, ln, 0), (0, 0, 0.9), 0.65),  # wall under the windows
        Rect((x, 0, 0.9), (0, ln, 0), (0, 0, 1.7), 0.05, True),  # glass
        Rect((x, 0, 2.6), (0, ln, 0), (0, 0, h - 2.6), 0.65),  # lintel
        # radiator: a 0.1 m deep slab along the whole wall
        Rect((xr, 0, 0.2), (0, ln, 0), (0, 0, 0.6), 0.55),
        Rect((min(x, xr), 0, 0.8), (abs(rad), 0, 0), (0, ln, 0), 0.55),
    ]


def _columns(x_wall, ln, ys, h) -> tuple[list[Rect], list]:
    rects, obst = [], []
    for yc in ys:
        x0, x1 = (0.0, 0.3) if x_wall == 0 else (x_wall - 0.3, x_wall)
        rects += _box(x0, x1, yc - 0.2, yc + 0.2, 0.0, h, 0.6)
        obst.append((x0, x1, yc - 0.2, yc + 0.2))
    return rects, obst


def _room125(empty: bool = False) -> Room:
    w, ln, h = 8.0, 11.0, 3.0
    rects = _shell(w, ln, h) + _side_wall(0.0, ln, h, False)
    if empty:
        return Room("empty", w, ln, h, rects + _side_wall(w, ln, h, False), [])
    rects += _side_wall(w, ln, h, True)
    ys = [ln - ln / 3, ln - 2 * ln / 3]  # columns, counted from the north
    cr, obst = _columns(w, ln, ys, h)
    rects += cr
    # furniture: NW corner, up to the middle in width and to the first column lengthwise
    y_first = ys[0]
    rects += _box(0.0, 2.0, y_first, ln, 0.0, 1.6, 0.5)
    rects += _box(2.0, w / 2, y_first, ln, 0.0, 1.0, 0.45)
    rects += _box(2.0, w / 2, y_first + 1.5, ln, 1.0, 1.4, 0.55)
    obst.append((0.0, w / 2, y_first, ln))
    return Room("125", w, ln, h, rects, obst)


def _room126() -> Room:
    w, ln, h = 8.5, 14.0, 3.0
    rects = _shell(w, ln, h) + _side_wall(0.0, ln, h, True) + _side_wall(w, ln, h, False)
    ys = [ln - k * ln / 4 for k in (1, 2, 3)]
    cw, ow = _columns(0.0, ln, ys, h)
    ce, oe = _columns(w, ln, ys, h)
    rects += cw + ce
    # furniture against the east wall between the first and second columns, 1.5 m deep
    rects += _box(w - 1.5, w, ys[1] + 0.2, ys[0] - 0.2, 0.0, 1.2, 0.5)
    rects += _box(w - 0.8, w, ys[1] + 0.8, ys[0] - 0.6, 1.2, 1.8, 0.45)
    return Room("126", w, ln, h, rects, ow + oe + [(w - 1.5, w, ys[1] + 0.2, ys[0] - 0.2)])


ROOMS = {"125": lambda: _room125(), "126": _room126, "empty": lambda: _room125(empty=True)}


def room(name: str | int) -> Room:
    """Room ``"125"``, ``"126"`` or ``"empty"``."""
    key = str(name)
    if key not in ROOMS:
        raise ConfigError(f"room must be one of {sorted(ROOMS)}, got {name!r}")
    return ROOMS[key]()


@dataclass
class CastResult:
    """Per ray: range (m, inf where nothing is hit), |cos incidence|, reflectivity,
    specular flag and index of the rectangle hit (−1: none)."""

    range: np.ndarray
    cos: np.ndarray
    reflectivity: np.ndarray
    specular: np.ndarray
    index: np.ndarray


T_MIN = 1e-6
#: metres a rectangle's corners must lie beyond a bounding plane of the rays to be skipped
_CULL_MARGIN = 1e-6
#: side (rays) of the tiles the compiled caster culls the rectangles for
_TILE = 16


def cast_numpy(origin: np.ndarray, dirs: np.ndarray, table: np.ndarray) -> tuple:
    """Numpy twin: nearest hit of each ray (N, 3) from ``origin`` (3,)."""
    n = dirs.shape[0]
    best = np.full(n, np.inf)
    idx = np.full(n, -1, dtype=np.int64)
    cosb = np.zeros(n)
    for j in range(table.shape[0]):
        r = table[j]
        den = dirs[:, 0] * r[N] + dirs[:, 1] * r[N + 1] + dirs[:, 2] * r[N + 2]
        w0 = r[P0] - origin[0]
        w1 = r[P0 + 1] - origin[1]
        w2 = r[P0 + 2] - origin[2]
        num = w0 * r[N] + w1 * r[N + 1] + w2 * r[N + 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / den
        q0 = dirs[:, 0] * t - w0
        q1 = dirs[:, 1] * t - w1
        q2 = dirs[:, 2] * t - w2
        a = (q0 * r[U] + q1 * r[U + 1] + q2 * r[U + 2]) * r[INV_UU]
        b = (q0 * r[V] + q1 * r[V + 1] + q2 * r[V + 2]) * r[INV_VV]
        ok = (den != 0) & (t > T_MIN) & (t < best) & (a >= 0) & (a <= 1) & (b >= 0) & (b <= 1)
        best = np.where(ok, t, best)
        idx = np.where(ok, j, idx)
        cosb = np.where(ok, np.abs(den), cosb)
    return best, cosb, idx


if HAVE_NUMBA:

    @njit(cache=True)
    def _outside(table, j, origin, planes):  # pragma: no cover - compiled
        """Whether rectangle ``j`` lies wholly beyond one of ``planes`` (normals through the
        origin): all four corners beyond it by a margin put every point of it beyond."""
        for k in range(planes.shape[0]):
            far = True
            for c in range(4):
                px = table[j, P0] - origin[0]
                py = table[j, P0 + 1] - origin[1]
                pz = table[j, P0 + 2] - origin[2]
                if c == 1 or c == 3:
                    px += table[j, U]
                    py += table[j, U + 1]
                    pz += table[j, U + 2]
                if c == 2 or c == 3:
                    px += table[j, V]
                    py += table[j, V + 1]
                    pz += table[j, V + 2]
                if px * planes[k, 0] + py * planes[k, 1] + pz * planes[k, 2] > -_CULL_MARGIN:
                    far = False
                    break
            if far:
                return True
        return False

    @njit(cache=True)
    def _tile_planes(dirs, rows, cols, r0, r1, c0, c1):  # pragma: no cover - compiled
        """Normals ``n`` (k, 3) with ``d·n ≥ 0`` for every ray ``d`` of one tile.

        Around the rays' mean direction ``f`` their slopes ``d·e/d·f`` on two axes ``e ⊥ f``
        lie in [lo, hi]; ``hi·f − e`` and ``e − lo·f`` bound them and ``f`` itself is the
        plane behind the camera. The slopes are widened a little so that rounding never puts a
        ray outside. None (shape (0, 3)) when the rays do not all lie in front of one plane.
        """
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        for r in range(r0, r1):
            for c in range(c0, c1):
                i = r * cols + c
                f0 += dirs[i, 0]
                f1 += dirs[i, 1]
                f2 += dirs[i, 2]
        norm = np.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        if not norm > 0.0:
            return np.zeros((0, 3))
        f0 /= norm
        f1 /= norm
        f2 /= norm
        # e1 = f × helper, e2 = f × e1
        if abs(f0) < 0.9:
            h0, h1, h2 = 1.0, 0.0, 0.0
        else:
            h0, h1, h2 = 0.0, 1.0, 0.0
        a0 = f1 * h2 - f2 * h1
        a1 = f2 * h0 - f0 * h2
        a2 = f0 * h1 - f1 * h0
        na = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        a0 /= na
        a1 /= na
        a2 /= na
        b0 = f1 * a2 - f2 * a1
        b1 = f2 * a0 - f0 * a2
        b2 = f0 * a1 - f1 * a0
        lo1 = np.inf
        hi1 = -np.inf
        lo2 = np.inf
        hi2 = -np.inf
        for r in range(r0, r1):
            for c in range(c0, c1):
                i = r * cols + c
                along = dirs[i, 0] * f0 + dirs[i, 1] * f1 + dirs[i, 2] * f2
                if not along > 1e-3:
                    return np.zeros((0, 3))
                s1 = (dirs[i, 0] * a0 + dirs[i, 1] * a1 + dirs[i, 2] * a2) / along
                s2 = (dirs[i, 0] * b0 + dirs[i, 1] * b1 + dirs[i, 2] * b2) / along
                lo1 = min(lo1, s1)
                hi1 = max(hi1, s1)
                lo2 = min(lo2, s2)
                hi2 = max(hi2, s2)
        planes = np.empty((5, 3))
        planes[0, 0], planes[0, 1], planes[0, 2] = f0, f1, f2
        pad1 = 1e-9 + 1e-9 * max(abs(lo1), abs(hi1))
        pad2 = 1e-9 + 1e-9 * max(abs(lo2), abs(hi2))
        for q, (e0, e1_, e2_, lo, hi, pad) in enumerate(
            ((a0, a1, a2, lo1, hi1, pad1), (b0, b1, b2, lo2, hi2, pad2))
        ):
            planes[1 + 2 * q, 0] = (hi + pad) * f0 - e0
            planes[1 + 2 * q, 1] = (hi + pad) * f1 - e1_
            planes[1 + 2 * q, 2] = (hi + pad) * f2 - e2_
            planes[2 + 2 * q, 0] = e0 - (lo - pad) * f0
            planes[2 + 2 * q, 1] = e1_ - (lo - pad) * f1
            planes[2 + 2 * q, 2] = e2_ - (lo - pad) * f2
        return planes

    @njit(parallel=True, cache=True)
    def _cast_numba(origin, dirs, table, rows, cols, best, cosb, idx):  # pragma: no cover
        # The rays are an image of rows × cols (a flat list is one row). They are cast in
        # tiles of _TILE × _TILE: a rectangle wholly outside the planes that bound a tile's
        # rays cannot be hit by any of them and is skipped for that tile. The rest are tried
        # in table order, as in the twin, so ties between rectangles resolve the same way.
        m = table.shape[0]
        # w = p0 − origin and num = w·n depend on the rectangle only: once per call, not per
        # ray (the same operations in the same order as the twin, so the same bits)
        w = np.empty((m, 3))
        num = np.empty(m)
        for j in range(m):
            w[j, 0] = table[j, P0] - origin[0]
            w[j, 1] = table[j, P0 + 1] - origin[1]
            w[j, 2] = table[j, P0 + 2] - origin[2]
            num[j] = w[j, 0] * table[j, N] + w[j, 1] * table[j, N + 1] + w[j, 2] * table[j, N + 2]
        tr = (rows + _TILE - 1) // _TILE
        tc = (cols + _TILE - 1) // _TILE
        for t in numba.prange(tr * tc):
            r0 = (t // tc) * _TILE
            c0 = (t % tc) * _TILE
            r1 = min(rows, r0 + _TILE)
            c1 = min(cols, c0 + _TILE)
            planes = _tile_planes(dirs, rows, cols, r0, r1, c0, c1)
            live = np.empty(m, np.int64)
            n_live = 0
            for j in range(m):
                if not _outside(table, j, origin, planes):
                    live[n_live] = j
                    n_live += 1
            for r in range(r0, r1):
                for c in range(c0, c1):
                    i = r * cols + c
                    d0, d1, d2 = dirs[i, 0], dirs[i, 1], dirs[i, 2]
                    bt = np.inf
                    bj = -1
                    bc = 0.0
                    for jj in range(n_live):
                        j = live[jj]
                        den = d0 * table[j, N] + d1 * table[j, N + 1] + d2 * table[j, N + 2]
                        if den == 0.0:
                            continue
                        tt = num[j] / den
                        if not (tt > T_MIN and tt < bt):
                            continue
                        q0 = d0 * tt - w[j, 0]
                        q1 = d1 * tt - w[j, 1]
                        q2 = d2 * tt - w[j, 2]
                        a = (
                            q0 * table[j, U] + q1 * table[j, U + 1] + q2 * table[j, U + 2]
                        ) * table[j, INV_UU]
                        if a < 0.0 or a > 1.0:
                            continue
                        b = (
                            q0 * table[j, V] + q1 * table[j, V + 1] + q2 * table[j, V + 2]
                        ) * table[j, INV_VV]
                        if b < 0.0 or b > 1.0:
                            continue
                        bt = tt
                        bj = j
                        bc = abs(den)
                    best[i] = bt
                    idx[i] = bj
                    cosb[i] = bc


def cast(
    origin: np.ndarray, dirs: np.ndarray, table: np.ndarray, *, backend: str = "auto"
) -> CastResult:
    """Cast unit rays ``dirs`` (…, 3) from ``origin`` (3,) against a :meth:`Room.table`.

    ``backend``: ``"numba"``, ``"numpy"`` or ``"auto"`` (numba when installed).
    """
    if backend not in ("auto", "numba", "numpy"):
        raise ConfigError(f"backend must be auto, numba or numpy, got {backend!r}")
    if backend == "numba" and not HAVE_NUMBA:
        raise ConfigError("backend 'numba' needs numba: pip install 'cinav[numba]'")
    shape = dirs.shape[:-1]
    d = np.ascontiguousarray(dirs.reshape(-1, 3), dtype=np.float64)
    o = np.asarray(origin, dtype=np.float64)
    tab = np.ascontiguousarray(table, dtype=np.float64)
    if backend == "numpy" or (backend == "auto" and not HAVE_NUMBA):
        best, cosb, idx = cast_numpy(o, d, tab)
    else:
        n = d.shape[0]
        best, cosb, idx = np.empty(n), np.empty(n), np.empty(n, dtype=np.int64)
        rows, cols = (shape[-2], shape[-1]) if len(shape) >= 2 else (1, n)
        if rows * cols != n:  # pragma: no cover - shape[:-2] > 1: a stack of images
            rows, cols = 1, n
        _cast_numba(o, d, tab, rows, cols, best, cosb, idx)
    hit = idx >= 0
    refl = np.where(hit, tab[idx, REFL], 0.0)
    spec = hit & (tab[idx, SPEC] > 0)
    return CastResult(
        best.reshape(shape), cosb.reshape(shape), refl.reshape(shape),
        spec.reshape(shape), idx.reshape(shape),
    )  # fmt: skip
