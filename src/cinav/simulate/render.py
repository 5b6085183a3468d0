"""The forward camera of the optical walks: a column ray caster (thesis appendices C, D.2).

The robot's camera was a Sony EVI-D30 at its widest zoom: 48.8° × 37.6° angles of view.
Its NTSC frames (640 × 480) were stored deinterlaced (one field: 240 lines) and cropped of
their black rims, giving 628 × 242 images in which objects look stretched horizontally
(D.2.1, figure D.2). :class:`Camera` reproduces that: a pinhole with 628 columns over 48.8°
and 242 rows over 37.6°, so a pixel is about twice as wide as it is tall in the scene.

:class:`Scene` compiles a :class:`~cinav.simulate.building.Building` and a
:class:`Lighting` into flat arrays once; :meth:`Scene.render` then draws one view per call,
with the numba kernel (``pip install cinav[fast]``) or its numpy twin
(:mod:`cinav.simulate._kernels`). What it models:

- perspective-correct walls (the depth along the optical axis, not the ray length, scales
  the heights), texture mapping along the wall (u) and in height (v);
- occlusion by nearer, lower objects: each column is painted far to near;
- shading: a global ambient level, a falloff with distance, a darker tone for walls seen
  at grazing angles, floor and ceiling shaded per row (a sheen of the polished floor towards
  the horizon), lamps and window glass as emissive patches;
- sunlight for the natural-light walks: sun patches through the windows on floor and walls,
  with the hard shadows of columns and furniture (precomputed per lighting, see Notes);
- a slight blur, the camera's saturating response curve and sensor noise.

Notes
-----
Sunlight is exact for the floor up to the 10 cm grid of its light map (bilinear, which
softens the shadow edges over about 10 cm). On walls it is exact along the wall (5 cm
samples) and in height within the limits of one interval per sample: the lit heights are
those whose ray to the sun passes the glass of the first window it meets, minus the heights
shadowed by the nearer objects it crosses; an object that shadows only a middle band of a
lit interval removes its smaller side instead. Sunlight does not reach the ceiling, and
light does not bounce (the ambient level stands for all indirect light). Box tops are not
drawn (the boxes of the building are at least as tall as the camera).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cinav._checks import check_int, check_positive, check_real
from cinav.config import Config
from cinav.errors import ConfigError, InputError
from cinav.simulate import _kernels as K
from cinav.simulate.building import Building

__all__ = ["BACKENDS", "HAVE_NUMBA", "Camera", "Lighting", "Scene", "sun_intervals"]

HAVE_NUMBA = K.HAVE_NUMBA
BACKENDS = ("auto", "numba", "numpy")

#: response curve y = 255·(1 − exp(−k·x))^(1/γ): a surface of reflectance ≈ 0.75 under
#: full light gives ≈ 170, lamps and window glass saturate
RESPONSE_K = 1.5
LUT_PER_UNIT = 1024
LUT_RANGE = 4.0


@dataclass(frozen=True)
class Camera(Config):
    """The robot's camera: image size, angles of view and mounting (frozen, checked).

    Attributes
    ----------
    width : int
        Image width in pixels (628, the stored images of D.2.1).
    height : int
        Image height in pixels (242, D.2.1).
    hfov_deg : float
        Horizontal angle of view (EVI-D30 at its widest: 48.8°).
    vfov_deg : float
        Vertical angle of view (EVI-D30 at its widest: 37.6°).
    height_m : float
        Height of the optical centre above the floor (on top of the Pioneer 2: ≈ 0.45 m).
    forward_m : float
        Distance of the optical centre ahead of the robot's rotation centre.
    """

    width: int = 628
    height: int = 242
    hfov_deg: float = 48.8
    vfov_deg: float = 37.6
    height_m: float = 0.45
    forward_m: float = 0.1

    def __post_init__(self) -> None:
        check_int("Camera.width", self.width, low=2)
        check_int("Camera.height", self.height, low=2)
        for name in ("hfov_deg", "vfov_deg"):
            v = check_real(f"Camera.{name}", getattr(self, name), low=0.0, high=170.0)
            if v in (0.0, 170.0):
                raise ConfigError(f"Camera.{name}: expected an angle in (0°, 170°), got {v}")
        check_positive("Camera.height_m", self.height_m, allow_zero=False)
        check_real("Camera.forward_m", self.forward_m, low=-math.inf)

    @property
    def fx(self) -> float:
        """Horizontal focal length, pixels."""
        return (self.width / 2) / math.tan(math.radians(self.hfov_deg) / 2)

    @property
    def fy(self) -> float:
        """Vertical focal length, pixels (about half of ``fx``: the deinterlaced field)."""
        return (self.height / 2) / math.tan(math.radians(self.vfov_deg) / 2)

    @property
    def cy(self) -> float:
        """Row of the horizon (the optical axis is horizontal)."""
        return self.height / 2


@dataclass(frozen=True)
class Lighting(Config):
    """How a scene is lit and how the camera responds (frozen, checked).

    Attributes
    ----------
    ambient : float
        Level of the artificial and diffuse light on every surface (1 = the third floor's
        ceiling lamps).
    exposure : float
        Camera gain before the response curve.
    gamma : float
        Exponent 1/γ of the response curve.
    sun_intensity : float
        Direct sunlight added on the sunlit patches (0: no sun).
    sun_azimuth_deg : float
        Direction towards the sun in the plan (0° = +x, counter-clockwise positive).
    sun_elevation_deg : float
        Height of the sun above the horizon.
    window_level : float
        Multiplies the brightness of window glass (the sky seen through it).
    distance_falloff : float
        Per metre: surfaces at depth t are lit by ``1 / (1 + falloff·t)``.
    floor_sheen : float
        Reflection of the polished floor, growing towards the horizon.
    facing_min : float
        Relative light of a wall seen edge-on (1 = seen face-on).
    noise_sigma : float
        Standard deviation of the sensor noise, grey levels.
    blur : bool
        Apply the slight 3 × 3 blur of the lens and the deinterlacing.
    """

    ambient: float = 1.0
    exposure: float = 1.0
    gamma: float = 1.0
    sun_intensity: float = 0.0
    sun_azimuth_deg: float = 270.0
    sun_elevation_deg: float = 30.0
    window_level: float = 1.0
    distance_falloff: float = 0.05
    floor_sheen: float = 0.08
    facing_min: float = 0.7
    noise_sigma: float = 1.5
    blur: bool = True

    def __post_init__(self) -> None:
        for name in ("ambient", "exposure", "gamma", "window_level"):
            check_positive(f"Lighting.{name}", getattr(self, name), allow_zero=False)
        for name in ("sun_intensity", "distance_falloff", "floor_sheen", "noise_sigma"):
            check_positive(f"Lighting.{name}", getattr(self, name))
        check_real("Lighting.sun_azimuth_deg", self.sun_azimuth_deg, low=-math.inf)
        elevation = check_real("Lighting.sun_elevation_deg", self.sun_elevation_deg, high=90.0)
        if elevation in (0.0, 90.0):
            raise ConfigError(f"Lighting.sun_elevation_deg: expected (0°, 90°), got {elevation}")
        check_real("Lighting.facing_min", self.facing_min, high=1.0)
        if not isinstance(self.blur, (bool, np.bool_)):
            raise ConfigError(f"Lighting.blur: expected true or false, got {self.blur!r}")

    def as_dict(self) -> dict:
        """Same as :meth:`to_dict` (what ``walk.json`` records per travel)."""
        return self.to_dict()


@functools.lru_cache(maxsize=16)
def _response_lut(gamma: float) -> np.ndarray:
    x = np.arange(int(LUT_RANGE * LUT_PER_UNIT)) / LUT_PER_UNIT
    return 255.0 * (1.0 - np.exp(-RESPONSE_K * x)) ** (1.0 / gamma)


def _segment_geometry(building: Building):
    """Geometry columns of every segment, as arrays (n,) — shared by sun and renderer."""
    segs = building.segments
    a = np.array([s.a for s in segs], dtype=float).reshape(-1, 2)
    b = np.array([s.b for s in segs], dtype=float).reshape(-1, 2)
    z0 = np.array([s.z0 for s in segs], dtype=float).reshape(-1, 2)
    z1 = np.array([s.z1 for s in segs], dtype=float).reshape(-1, 2)
    kind = np.array([s.kind for s in segs])
    glass = np.array([s.glass if s.glass is not None else (0.0, 0.0) for s in segs], dtype=float)
    return a, b, z0, z1, kind, glass.reshape(-1, 2)


def sun_intervals(
    building: Building,
    points: np.ndarray,
    *,
    azimuth_deg: float,
    elevation_deg: float,
    exclude: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Heights at which plan points are in direct sunlight.

    Parameters
    ----------
    building : Building
    points : ndarray, shape (n, 2)
        Plan positions, metres.
    azimuth_deg, elevation_deg : float
        Direction towards the sun.
    exclude : ndarray of int, shape (n,), optional
        A segment index per point to ignore (the wall the point lies on); −1 for none.

    Returns
    -------
    lo, hi : ndarray, shape (n,)
        The point at height z is sunlit when ``lo <= z < hi`` (``lo >= hi``: never).

    Notes
    -----
    The ray from the point towards the sun must pass the glass of the first window it
    meets in the plan below the ceiling; the nearer objects it crosses remove the heights
    they shadow (see the module Notes for the one approximation).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    a, b, z0, z1, kind, glass = _segment_geometry(building)
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    q = np.array([math.cos(az), math.sin(az)])
    tan_e = math.tan(el)
    H = building.ceiling_height_m
    excl = np.full(n, -1) if exclude is None else np.asarray(exclude)
    e = b - a
    taus: list[np.ndarray | None] = []
    svals: list[np.ndarray | None] = []
    for j in range(len(a)):
        den = q[0] * e[j, 1] - q[1] * e[j, 0]
        if den == 0 or kind[j] == "glass":
            taus.append(None)
            svals.append(None)
            continue
        w = a[j] - pts
        tau = (w[:, 0] * e[j, 1] - w[:, 1] * e[j, 0]) / den
        s = (w[:, 0] * q[1] - w[:, 1] * q[0]) / den
        ok = (tau > 1e-4) & (s >= 0) & (s <= 1) & (excl != j)
        taus.append(np.where(ok, tau, np.inf))
        svals.append(s)
    # the first window crossed
    tau_w = np.full(n, np.inf)
    g0 = np.zeros(n)
    g1 = np.zeros(n)
    for jw in np.flatnonzero(kind == "window"):
        tau_j = taus[jw]
        if tau_j is None:
            continue
        nearer = tau_j < tau_w
        tau_w = np.where(nearer, tau_j, tau_w)
        g0 = np.where(nearer, glass[jw, 0], g0)
        g1 = np.where(nearer, glass[jw, 1], g1)
    found = np.isfinite(tau_w)
    rise = np.where(found, tau_w, 0.0) * tan_e
    lo = np.where(found, g0 - rise, 0.0)
    hi = np.where(found, np.minimum(g1, H) - rise, 0.0)
    # nearer objects remove the heights they shadow
    for j in range(len(a)):
        tau_j, s = taus[j], svals[j]
        if tau_j is None or s is None or kind[j] == "window":  # s is None where tau_j is
            continue
        hit = found & (tau_j < tau_w) & (lo < hi)
        if not hit.any():
            continue
        rise_j = np.where(hit, tau_j, 0.0) * tan_e
        b_lo = z0[j, 0] + (z0[j, 1] - z0[j, 0]) * s - rise_j
        b_hi = z1[j, 0] + (z1[j, 1] - z1[j, 0]) * s - rise_j
        covers_lo = hit & (b_lo <= lo) & (b_hi > lo)
        covers_hi = hit & ~covers_lo & (b_hi >= hi) & (b_lo < hi)
        middle = hit & ~covers_lo & ~covers_hi & (b_lo > lo) & (b_hi < hi)
        keep_lower = middle & ((b_lo - lo) >= (hi - b_hi))
        new_lo = np.where(covers_lo | (middle & ~keep_lower), b_hi, lo)
        new_hi = np.where(covers_hi | keep_lower, b_lo, hi)
        lo, hi = new_lo, new_hi
    return lo, hi


class Scene:
    """A building and its lighting compiled for rendering.

    Parameters
    ----------
    building : Building
    camera : Camera, optional
    lighting : Lighting, optional
    grid_cell_m : float, default 0.1
        Cell of the floor / ceiling material grid and of the sun's light map on the floor.

    Notes
    -----
    A scene keeps work buffers between calls: use one scene per thread.

    Examples
    --------
    >>> from cinav.simulate.building import floor3
    >>> scene = Scene(floor3(), lighting=Lighting(noise_sigma=0))
    >>> img = scene.render((5.0, -3.0, -math.pi / 2))   # in corridor 1, facing south
    >>> img.shape, img.dtype.name
    ((242, 628), 'uint8')
    """

    def __init__(
        self,
        building: Building,
        camera: Camera | None = None,
        lighting: Lighting | None = None,
        *,
        grid_cell_m: float = 0.1,
    ) -> None:
        self.building = building
        self.camera = camera or Camera()
        self.lighting = lighting or Lighting()
        if not building.segments:
            raise InputError(f"building {building.name!r} has no segments")
        if not grid_cell_m > 0:
            raise ConfigError(f"grid_cell_m must be positive, got {grid_cell_m}")
        self._compile_textures()
        self._compile_segments()
        self._compile_grid(grid_cell_m)
        self._compile_rows()
        cam = self.camera
        xs = (np.arange(cam.width) + 0.5 - cam.width / 2) / cam.fx
        self._xs = xs
        self._inv_norm = 1.0 / np.sqrt(1.0 + xs * xs)
        self._tan_half = (cam.width / 2) / cam.fx
        self._lut = _response_lut(float(self.lighting.gamma))
        self._scratch: dict[str, np.ndarray] | None = None

    # --- compilation --------------------------------------------------------------------

    def _compile_textures(self) -> None:
        b = self.building
        names = list(b.textures)
        images = [b.textures[n].image for n in names]
        names += ["__floor__", "__ceiling__"]
        images += [np.full((1, 1), 0.4, np.float32), np.full((1, 1), 0.7, np.float32)]
        self._tex_index = {n: i for i, n in enumerate(names)}
        info = np.zeros((len(images), 3), dtype=np.int64)
        off = 0
        for i, im in enumerate(images):
            info[i] = (off, im.shape[0], im.shape[1])
            off += im.size
        self._texinfo = info
        self._atlas = np.concatenate([im.ravel() for im in images]).astype(np.float32)

    def _compile_segments(self) -> None:
        b, lt = self.building, self.lighting
        H = b.ceiling_height_m
        segs = b.segments
        n = len(segs)
        F = np.zeros((n, K.SEG_COLS))
        Ti = np.zeros((n, 3), dtype=np.int64)  # the integer table
        full = np.zeros(n, dtype=bool)
        for i, s in enumerate(segs):
            tex = b.textures[s.texture]
            ex, ey = s.b[0] - s.a[0], s.b[1] - s.a[1]
            length = math.hypot(ex, ey)
            F[i, K.AX], F[i, K.AY], F[i, K.EX], F[i, K.EY] = s.a[0], s.a[1], ex, ey
            F[i, K.LEN] = length
            F[i, K.Z0A], F[i, K.DZ0] = s.z0[0], s.z0[1] - s.z0[0]
            F[i, K.Z1A], F[i, K.DZ1] = s.z1[0], s.z1[1] - s.z1[0]
            F[i, K.U0] = s.u_offset_m
            F[i, K.INV_UREP] = 1.0 / (s.u_repeat_m or tex.width_m)
            F[i, K.ZTOP] = s.z_top_m if s.z_top_m is not None else max(s.z1)
            F[i, K.INV_VREP] = 1.0 / (s.v_repeat_m or tex.height_m)
            F[i, K.BRIGHT] = s.brightness * (lt.window_level if s.kind == "glass" else 1.0)
            F[i, K.NX], F[i, K.NY] = -ey / length, ex / length
            Ti[i, K.TEX] = self._tex_index[s.texture]
            full[i] = min(s.z0) <= 0 and min(s.z1) >= H - 1e-9 and s.kind != "glass"
        sun_lo = np.zeros(1)
        sun_hi = np.zeros(1)
        if lt.sun_intensity > 0:
            sun_lo, sun_hi = self._compile_sun(F, Ti)
        self._full, self._fulli = F[full], Ti[full]
        self._part, self._parti = F[~full], Ti[~full]
        self._sun_lo, self._sun_hi = sun_lo, sun_hi
        self.n_full, self.n_part = int(full.sum()), int((~full).sum())

    def _compile_sun(self, F: np.ndarray, Ti: np.ndarray):
        """Sample every wall every 5 cm: its lit heights, sunlit side and sun gain."""
        b, lt = self.building, self.lighting
        az, el = math.radians(lt.sun_azimuth_deg), math.radians(lt.sun_elevation_deg)
        q = np.array([math.cos(az), math.sin(az)])
        pts, owner, offs = [], [], 0
        for i, s in enumerate(b.segments):
            if s.kind == "glass":
                continue
            ex, ey = F[i, K.EX], F[i, K.EY]
            cross = ex * q[1] - ey * q[0]
            if cross == 0:
                continue
            side = 1.0 if cross > 0 else -1.0
            nrm = side * np.array([F[i, K.NX], F[i, K.NY]])
            m = max(1, math.ceil(F[i, K.LEN] / 0.05))
            u = (np.arange(m) + 0.5) / m
            p = np.array(s.a)[None, :] + u[:, None] * np.array([ex, ey])[None, :] + 0.002 * nrm
            pts.append(p)
            owner.append(np.full(m, i))
            F[i, K.SUN_SIDE] = side
            F[i, K.SUN_GAIN] = abs(F[i, K.NX] * q[0] + F[i, K.NY] * q[1]) * math.cos(el)
            Ti[i, K.SUN_OFF], Ti[i, K.SUN_N] = offs, m
            offs += m
        if not pts:
            return np.zeros(1), np.zeros(1)
        lo, hi = sun_intervals(
            b,
            np.concatenate(pts),
            azimuth_deg=lt.sun_azimuth_deg,
            elevation_deg=lt.sun_elevation_deg,
            exclude=np.concatenate(owner),
        )
        return lo, hi

    def _compile_grid(self, cell: float) -> None:
        b, lt = self.building, self.lighting
        x0, y0, x1, y1 = b.bounds
        x0, y0 = x0 - 0.2, y0 - 0.2
        gw = math.ceil((x1 + 0.2 - x0) / cell)
        gh = math.ceil((y1 + 0.2 - y0) / cell)
        xc = x0 + (np.arange(gw) + 0.5) * cell
        yc = y0 + (np.arange(gh) + 0.5) * cell
        mats = [[1.0, 1.0, 0.0, 0.0, 1.0], [1.0, 1.0, 0.0, 0.0, 1.0]]
        matsi = [self._tex_index["__floor__"], self._tex_index["__ceiling__"]]
        grids = []
        for zones, default in ((b.floor_zones, 0), (b.ceiling_zones, 1)):
            g = np.full((gh, gw), default, dtype=np.int32)
            for z in zones:
                tex = b.textures[z.texture]
                mats.append([1.0 / tex.width_m, 1.0 / tex.height_m, *z.offset, z.brightness])
                matsi.append(self._tex_index[z.texture])
                cx = (xc >= z.x0) & (xc < z.x1)
                cyy = (yc >= z.y0) & (yc < z.y1)
                g[np.ix_(cyy, cx)] = len(mats) - 1
            grids.append(g)
        self._fmat, self._cmat = grids
        self._mats = np.array(mats, dtype=float)
        self._matsi = np.array(matsi, dtype=np.int64)
        self._grid = (x0, y0, 1.0 / cell)
        if lt.sun_intensity > 0:
            gx, gy = np.meshgrid(xc, yc)
            lo, hi = sun_intervals(
                b,
                np.column_stack([gx.ravel(), gy.ravel()]),
                azimuth_deg=lt.sun_azimuth_deg,
                elevation_deg=lt.sun_elevation_deg,
            )
            z_floor = 0.001
            self._lmap = ((lo <= z_floor) & (hi > z_floor)).astype(np.float64).reshape(gh, gw)
        else:
            self._lmap = np.zeros((2, 2))
        self._floor_sun = math.sin(math.radians(lt.sun_elevation_deg))

    def _compile_rows(self) -> None:
        cam, lt, H = self.camera, self.lighting, self.building.ceiling_height_m
        yr = np.arange(cam.height) + 0.5 - cam.cy
        with np.errstate(divide="ignore"):
            fd = np.where(yr > 0, cam.height_m * cam.fy / yr, 0.0)
            cd = np.where(yr < 0, (H - cam.height_m) * cam.fy / -yr, 0.0)
        rows = np.zeros((5, cam.height))
        rows[K.R_FDEPTH] = fd
        rows[K.R_FSHADE] = 1.0 / (1.0 + lt.distance_falloff * fd)
        rows[K.R_SHEEN] = lt.floor_sheen * fd / (fd + 3.0)
        rows[K.R_CDEPTH] = cd
        rows[K.R_CSHADE] = 1.0 / (1.0 + lt.distance_falloff * cd)
        self._rows = rows

    # --- rendering ----------------------------------------------------------------------

    def with_lighting(self, lighting: Lighting) -> Scene:
        """The same building and camera under another lighting (recompiled)."""
        return Scene(self.building, self.camera, lighting, grid_cell_m=1.0 / self._grid[2])

    def _cull(self, table: np.ndarray, ox: float, oy: float, ct: float, st: float):
        """Indices of the segments that may be hit in the field of view (conservative)."""
        if table.shape[0] == 0:
            return np.zeros(0, dtype=np.int64)
        ax, ay = table[:, K.AX] - ox, table[:, K.AY] - oy
        bx, by = ax + table[:, K.EX], ay + table[:, K.EY]
        fa, fb = ax * ct + ay * st, bx * ct + by * st  # depth
        la, lb = ax * st - ay * ct, bx * st - by * ct  # to the right
        k = self._tan_half * 1.01
        behind = (fa < 0.01) & (fb < 0.01)
        right = (la > fa * k + 1e-6) & (lb > fb * k + 1e-6)
        left = (la < -fa * k - 1e-6) & (lb < -fb * k - 1e-6)
        return np.flatnonzero(~(behind | right | left))

    def render(
        self,
        pose: Sequence[float],
        *,
        noise_seed: int = 0,
        sun_scale: float = 1.0,
        exposure_scale: float = 1.0,
        backend: str = "auto",
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """Render the camera view from a robot pose.

        Parameters
        ----------
        pose : (x, y, theta)
            Robot position in the building's plan (metres) and heading (radians, 0 = +x,
            counter-clockwise positive).
        noise_seed : int
            Seed of the sensor noise of this frame (≥ 0).
        sun_scale : float
            Multiplies the sun's intensity (passing clouds).
        exposure_scale : float
            Multiplies the camera's exposure (its automatic gain).
        backend : {"auto", "numba", "numpy"}
            ``"auto"`` takes numba when installed.
        out : ndarray of uint8, shape (height, width), optional

        Returns
        -------
        ndarray of uint8, shape (height, width)
        """
        if backend not in BACKENDS:
            raise ConfigError(f"backend must be one of {BACKENDS}, got {backend!r}")
        if backend == "numba" and not HAVE_NUMBA:
            raise ConfigError(
                "backend='numba' needs numba: pip install 'cinav[fast]' (or use backend='numpy')"
            )
        use_numba = backend == "numba" or (backend == "auto" and HAVE_NUMBA)
        x, y, th = (float(v) for v in pose)
        if not all(math.isfinite(v) for v in (x, y, th)):
            raise InputError(f"pose must be finite, got {tuple(pose)}")
        if noise_seed < 0:
            raise InputError(f"noise_seed must be ≥ 0, got {noise_seed}")
        cam, lt = self.camera, self.lighting
        ct, st = math.cos(th), math.sin(th)
        ox, oy = x + cam.forward_m * ct, y + cam.forward_m * st
        P = np.zeros(K.N_PARAMS)
        P[K.P_OX], P[K.P_OY], P[K.P_COS], P[K.P_SIN] = ox, oy, ct, st
        P[K.P_FY], P[K.P_CY], P[K.P_CAMH] = cam.fy, cam.cy, cam.height_m
        P[K.P_AMB], P[K.P_ATTEN] = lt.ambient, lt.distance_falloff
        P[K.P_SUNK] = lt.sun_intensity * float(sun_scale)
        P[K.P_FLOORSUN] = self._floor_sun
        P[K.P_GSCALE] = lt.exposure * float(exposure_scale) * LUT_PER_UNIT
        P[K.P_NOISE] = lt.noise_sigma * math.sqrt(3.0)  # the hash noise has sd 1/√3
        P[K.P_TMIN] = 0.02
        P[K.P_BLUR] = 1.0 if lt.blur else 0.0
        P[K.P_GX0], P[K.P_GY0], P[K.P_INVCELL] = self._grid
        P[K.P_LIGHTMAP] = 1.0 if lt.sun_intensity > 0 else 0.0
        P[K.P_FACEMIN] = lt.facing_min
        key = int(K.splitmix64(np.array([noise_seed], dtype=np.uint64))[0])
        fi = self._cull(self._full, ox, oy, ct, st)
        pi = self._cull(self._part, ox, oy, ct, st)
        full, fulli = self._full[fi], self._fulli[fi]
        part, parti = self._part[pi], self._parti[pi]
        if out is None:
            out = np.empty((cam.height, cam.width), dtype=np.uint8)
        elif out.shape != (cam.height, cam.width) or out.dtype != np.uint8:
            raise InputError(f"out must be uint8 of shape {(cam.height, cam.width)}")
        args = (
            P, key, self._xs, self._inv_norm, self._rows, full, fulli, part, parti,
            self._atlas, self._texinfo, self._sun_lo, self._sun_hi, self._mats, self._matsi,
            self._fmat, self._cmat, self._lmap, self._lut, out,
        )  # fmt: skip
        if use_numba:
            return K.render_numba(*args, self._work())
        return K.render_numpy(*args)

    def _work(self) -> dict[str, np.ndarray]:
        if self._scratch is None:
            W, H = self.camera.width, self.camera.height
            self._scratch = {
                "buf": np.zeros((W, H)),
                "tmp": np.zeros((H, W)),
                "hit_t": np.zeros((W, K.MAX_HITS)),
                "hit_s": np.zeros((W, K.MAX_HITS)),
                "hit_j": np.zeros((W, K.MAX_HITS), dtype=np.int64),
            }
        return self._scratch
