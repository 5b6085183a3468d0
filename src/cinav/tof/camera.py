"""The Swissranger SR-3000 sensor model (thesis appendix C.2.4, tables C.1 and C.8).

Camera frame (the raw one, as the camera delivers it): ``x`` along the 176 image columns,
``y`` along the 144 rows, ``z`` the optical axis; images are (144, 176) arrays. Each pixel has
a fixed ray ("each pixel has a correspondence to fixed azimuth and zenith angles", C.2.4); we
use a pinhole whose focal lengths give the field of view 47.5° × 39.6° of table C.8.

:func:`measure` turns true radial ranges (metres) into what the camera stores:

* **phase wrap**: D = L·φ/(2π) with L = c/(2·f_m) (eqs. C.1, C.2), f_m = 20 MHz, so
  L = 7.49 m (C.8 rounds it to 7.5 m): a wall at 9 m reads ≈ 1.5 m;
* **amplitude** ∝ reflectivity · cos(incidence) · exposure / r², saturating at the 16-bit
  ceiling, plus shot noise;
* **distance noise**: σ(r) interpolates table C.1 (2.5 mm at 0.3 m, 6 at 1 m, 13 at 2 m,
  22 at 3 m, extrapolated linearly beyond), measured on the central pixel of a bright target;
  we take that target as reflectivity 1 head-on and let σ grow as 1/√amplitude below it;
* **mixed pixels**: where a neighbouring ray's range differs by more than
  ``mixed_threshold_m`` the pixel sees both surfaces with probability ``mixed_probability``
  and reads a random blend of the two depths;
* **outliers**: rays that hit nothing and specular (glass) pixels read a random distance with
  a very low amplitude ("pixels without any object in their line of sight present
  measurements spread along all distances, caused by specular reflections", chapter 3);
  a small fraction of all pixels do too;
* **quantisation**: distance uint16 mm, amplitude uint16, x/y/z int16 mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cinav._checks import check_int, check_real
from cinav.config import Config
from cinav.errors import ConfigError, InputError

try:  # numba is an optional extra
    import numba

    from cinav._numba import njit

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised when the extra is absent
    HAVE_NUMBA = False

__all__ = [
    "AMBIGUITY_RANGE_M",
    "FOV_DEG",
    "HEIGHT",
    "SPEED_OF_LIGHT",
    "SR3000",
    "WIDTH",
    "ToFFrame",
    "distance_sigma_mm",
    "measure",
    "pixel_rays",
]

WIDTH = 176
HEIGHT = 144
#: field of view (columns, rows), degrees, table C.8
FOV_DEG = (47.5, 39.6)
SPEED_OF_LIGHT = 299_792_458.0
MODULATION_HZ = 20e6
#: non-ambiguity range L = c / (2 f_m), eq. C.2
AMBIGUITY_RANGE_M = SPEED_OF_LIGHT / (2.0 * MODULATION_HZ)

#: table C.1: operating range (m) → distance resolution (mm), central pixel
TABLE_C1_RANGE_M = np.array([0.3, 1.0, 2.0, 3.0])
TABLE_C1_SIGMA_MM = np.array([2.5, 6.0, 13.0, 22.0])


def pixel_rays(
    width: int = WIDTH, height: int = HEIGHT, fov_deg: tuple[float, float] = FOV_DEG
) -> np.ndarray:
    """Unit ray direction of every pixel in the raw camera frame, shape (height, width, 3).

    Pinhole through pixel centres: column ``c`` → x = (c + ½ − width/2)/f_x, row ``r`` →
    y = (r + ½ − height/2)/f_y, z = 1, with f = (size/2)/tan(fov/2), normalised.

    >>> rays = pixel_rays()
    >>> rays.shape
    (144, 176, 3)
    >>> bool(np.allclose(np.linalg.norm(rays, axis=-1), 1.0))
    True
    """
    fx = (width / 2) / math.tan(math.radians(fov_deg[0]) / 2)
    fy = (height / 2) / math.tan(math.radians(fov_deg[1]) / 2)
    xs = (np.arange(width) + 0.5 - width / 2) / fx
    ys = (np.arange(height) + 0.5 - height / 2) / fy
    d = np.empty((height, width, 3))
    d[..., 0] = xs[None, :]
    d[..., 1] = ys[:, None]
    d[..., 2] = 1.0
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def distance_sigma_mm(range_m: np.ndarray | float) -> np.ndarray:
    """Distance noise σ (mm) of a bright head-on target at ``range_m``: table C.1,
    interpolated linearly and extrapolated with the end slopes."""
    r = np.asarray(range_m, dtype=float)
    s = np.interp(r, TABLE_C1_RANGE_M, TABLE_C1_SIGMA_MM)
    lo_slope = (TABLE_C1_SIGMA_MM[1] - TABLE_C1_SIGMA_MM[0]) / 0.7
    hi_slope = TABLE_C1_SIGMA_MM[3] - TABLE_C1_SIGMA_MM[2]
    s = np.where(r > 3.0, TABLE_C1_SIGMA_MM[3] + hi_slope * (r - 3.0), s)
    s = np.where(r < 0.3, np.maximum(TABLE_C1_SIGMA_MM[0] + lo_slope * (r - 0.3), 0.5), s)
    return s


@dataclass(frozen=True)
class SR3000(Config):
    """Parameters of the sensor model (defaults: the SR-3000 of the thesis).

    Amplitude units: a head-on target of reflectivity 1 at 1 m with the default exposure
    (1/200 s) gives ``amplitude_at_1m`` counts. With 60 000 the dataset's reliability threshold
    R = I·D ≥ 6·10⁶ (I in counts, D in mm) keeps a surface when reflectivity·cos/r > 0.1 per
    metre: a ρ·cosθ = 0.5 wall up to 5 m, while any surface beyond the ambiguity range read
    wrapped (e.g. 9 m read as 1.5 m: R ≤ 60 000/81·1500 ≈ 1.1·10⁶) falls below it. The thesis
    does not give the camera's amplitude scale; this is our choice, made so that the
    thesis's threshold does what chapter 3 says it does.

    Attributes
    ----------
    width, height : int
        Pixels (the SR-3000's 176 × 144).
    fov_deg : tuple of float
        Horizontal and vertical field of view (degrees; 47.5 × 39.6).
    modulation_hz : float
        Modulation frequency (20 MHz: a 7.5 m ambiguity range).
    exposure_s : float
        Integration time (s).
    amplitude_at_1m : float
        Counts of a head-on reflectivity-1 target at 1 m with a 1/200 s exposure.
    saturation : int
        Largest amplitude count.
    amplitude_read_noise : float
        Read noise of the amplitude (counts).
    max_sigma_mm : float
        Cap of the range noise's standard deviation (mm).
    mixed_threshold_m : float
        Depth jump inside a pixel above which it may read a mixed range.
    mixed_probability : float
        Probability that such a pixel reads a mixture.
    specular_probability : float
        Probability that a specular surface sends a pixel a false range.
    outlier_fraction : float
        Fraction of pixels with a random range.
    outlier_amplitude : float
        Mean amplitude of those outliers (counts).
    """

    width: int = WIDTH
    height: int = HEIGHT
    fov_deg: tuple[float, float] = FOV_DEG
    modulation_hz: float = MODULATION_HZ
    exposure_s: float = 1.0 / 200.0
    amplitude_at_1m: float = 60_000.0
    saturation: int = 65_535
    amplitude_read_noise: float = 3.0
    max_sigma_mm: float = 1000.0
    mixed_threshold_m: float = 0.3
    mixed_probability: float = 0.5
    specular_probability: float = 0.6
    outlier_fraction: float = 0.002
    outlier_amplitude: float = 40.0

    def __post_init__(self) -> None:
        check_int("width", self.width, low=1)
        check_int("height", self.height, low=1)
        if self.width * self.height > 4096 * 4096:
            raise ConfigError(
                f"width × height: at most 4096² pixels, got {self.width}×{self.height}"
            )
        fov = tuple(self.fov_deg)
        if len(fov) != 2:
            raise ConfigError(f"fov_deg: expected (horizontal, vertical), got {self.fov_deg!r}")
        for k, v in zip(("fov_deg[0]", "fov_deg[1]"), fov, strict=True):
            if check_real(k, v, low=0.0, high=179.0) == 0.0:
                raise ConfigError(f"{k}: expected a field of view > 0 degrees, got {v!r}")
        object.__setattr__(self, "fov_deg", (float(fov[0]), float(fov[1])))
        for name in ("modulation_hz", "exposure_s", "amplitude_at_1m", "max_sigma_mm"):
            if check_real(name, getattr(self, name), high=1e12) == 0.0:
                raise ConfigError(f"{name}: expected a number > 0, got {getattr(self, name)!r}")
        check_int("saturation", self.saturation, low=1)
        for name in ("amplitude_read_noise", "mixed_threshold_m", "outlier_amplitude"):
            check_real(name, getattr(self, name), high=1e12)
        for name in ("mixed_probability", "specular_probability", "outlier_fraction"):
            check_real(name, getattr(self, name), high=1.0)

    @property
    def ambiguity_range_m(self) -> float:
        return SPEED_OF_LIGHT / (2.0 * self.modulation_hz)

    @property
    def amplitude_gain(self) -> float:
        """Counts·m² per unit reflectivity·cos at the chosen exposure."""
        return self.amplitude_at_1m * self.exposure_s * 200.0


@dataclass
class ToFFrame:
    """One stored frame: (height, width) arrays in the types of appendix E.2."""

    amplitude: np.ndarray  # uint16 counts
    distance: np.ndarray  # uint16 mm
    x: np.ndarray  # int16 mm, raw camera frame
    y: np.ndarray
    z: np.ndarray


def _mixed(
    r: np.ndarray, amp: np.ndarray, rng: np.random.Generator, cam: SR3000
) -> tuple[np.ndarray, np.ndarray]:
    """Blend each depth-edge pixel with the neighbour that differs most (4-neighbourhood)."""
    big = np.where(np.isfinite(r), r, 1e3)
    pad = np.pad(big, 1, mode="edge")
    apad = np.pad(amp, 1, mode="edge")
    h, w = r.shape
    nbr = np.stack(
        [pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]]
    )  # up, down, left, right
    anbr = np.stack([apad[:-2, 1:-1], apad[2:, 1:-1], apad[1:-1, :-2], apad[1:-1, 2:]])
    diff = np.abs(nbr - big)
    k = np.argmax(diff, axis=0)
    dmax = np.take_along_axis(diff, k[None], 0)[0]
    other = np.take_along_axis(nbr, k[None], 0)[0]
    aother = np.take_along_axis(anbr, k[None], 0)[0]
    u = rng.random((2, h, w))
    mix = (dmax > cam.mixed_threshold_m) & (u[0] < cam.mixed_probability)
    mix &= np.isfinite(r) & (other < 1e3)
    wgt = u[1]
    r2 = np.where(mix, wgt * big + (1 - wgt) * other, r)
    a2 = np.where(mix, wgt * amp + (1 - wgt) * aother, amp)
    return r2, a2


def measure(
    ranges: np.ndarray,
    incidence_cos: np.ndarray,
    reflectivity: np.ndarray,
    rng: np.random.Generator,
    *,
    specular: np.ndarray | None = None,
    camera: SR3000 = SR3000(),
    rays: np.ndarray | None = None,
    noise: bool = True,
    backend: str = "auto",
) -> ToFFrame:
    """What the SR-3000 stores for true radial ranges.

    Parameters
    ----------
    ranges : (height, width) float
        True radial range of each pixel's ray, metres; ``inf`` (or NaN) where it hits nothing.
    incidence_cos, reflectivity : (height, width) float
        |cos| of the angle between the ray and the surface normal; diffuse reflectivity 0..1.
    rng : numpy.random.Generator
        All randomness comes from it.
    specular : (height, width) bool, optional
        Pixels on specular surfaces (glass): with ``camera.specular_probability`` they read a
        random distance at a very low amplitude.
    camera : SR3000
        Sensor parameters.
    rays : (height, width, 3), optional
        Unit rays (default :func:`pixel_rays` of the camera); x, y, z = distance·ray.
    noise : bool
        False gives the noise-free model (wrap, amplitude, quantisation only).
    backend : {"auto", "numpy", "numba"}
        The noisy model runs as two compiled passes over the pixels when numba is installed
        (``"auto"``); ``"numpy"`` is the twin, which gives the same bytes for the same ``rng``.

    Returns
    -------
    ToFFrame
        amplitude uint16, distance uint16 mm, x/y/z int16 mm (raw camera frame).
    """
    if backend not in ("auto", "numpy", "numba"):
        raise ConfigError(f"backend must be auto, numpy or numba, got {backend!r}")
    if backend == "numba" and not HAVE_NUMBA:
        raise ConfigError("backend 'numba' needs numba: pip install 'cinav[fast]'")
    r = np.asarray(ranges, dtype=float)
    shape = (camera.height, camera.width)
    if r.shape != shape:
        raise InputError(f"ranges must have shape {shape}, got {r.shape}")
    cosv = np.broadcast_to(np.asarray(incidence_cos, dtype=float), shape)
    refl = np.broadcast_to(np.asarray(reflectivity, dtype=float), shape)
    if rays is None:
        rays = pixel_rays(camera.width, camera.height, camera.fov_deg)
    L = camera.ambiguity_range_m
    if noise and backend != "numpy" and HAVE_NUMBA:
        return _measure_compiled(r, cosv, refl, rng, specular, camera, rays)
    hit = np.isfinite(r) & (r > 0)
    rr = np.where(hit, r, np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        amp = np.where(hit, camera.amplitude_gain * refl * np.abs(cosv) / rr**2, 0.0)
    if noise:
        rr, amp = _mixed(rr, amp, rng, camera)
    ref_amp = np.where(hit, camera.amplitude_gain / np.where(hit, rr, 1.0) ** 2, 1.0)
    d = np.where(hit, rr, 0.0)
    if noise:
        sigma = distance_sigma_mm(d) * np.sqrt(ref_amp / np.maximum(amp, 1e-9))
        sigma = np.minimum(sigma, camera.max_sigma_mm) / 1000.0
        d = d + sigma * rng.standard_normal(shape)
        amp = amp + np.sqrt(np.maximum(amp, 0.0)) * rng.standard_normal(shape)
        amp = amp + camera.amplitude_read_noise * rng.standard_normal(shape)
        # random readings: no return, specular surfaces, and a few of the rest
        u = rng.random(shape)
        bad = ~hit | (u < camera.outlier_fraction)
        if specular is not None:
            bad |= np.asarray(specular, dtype=bool) & (
                rng.random(shape) < camera.specular_probability
            )
        nb = int(bad.sum())
        if nb:
            d[bad] = rng.random(nb) * L
            amp[bad] = rng.exponential(camera.outlier_amplitude, nb)
    d = np.mod(d, L)  # eq. C.1: only the phase is measured
    dist_mm = np.clip(np.rint(d * 1000.0), 0, 65_535).astype(np.uint16)
    amplitude = np.clip(np.rint(amp), 0, camera.saturation).astype(np.uint16)
    p = dist_mm.astype(float)[..., None] * rays
    xyz = np.clip(np.rint(p), -32_768, 32_767).astype(np.int16)
    return ToFFrame(amplitude, dist_mm, xyz[..., 0], xyz[..., 1], xyz[..., 2])


def _measure_compiled(
    r: np.ndarray,
    cosv: np.ndarray,
    refl: np.ndarray,
    rng: np.random.Generator,
    specular: np.ndarray | None,
    cam: SR3000,
    rays: np.ndarray,
) -> ToFFrame:
    """The noisy :func:`measure` in two numba passes, with the twin's random draws.

    Every draw whose size does not depend on the image is made first, in the twin's order and
    shapes, so the generator's stream is the same; the outlier count is known after the first
    pass, and its draws come between the passes, as in the twin. The passes repeat the twin's
    float operations one for one (no fastmath), so the bytes are equal; a test checks it.
    """
    shape = r.shape
    u_mix = rng.random((2, *shape))
    n_dist = rng.standard_normal(shape)
    n_shot = rng.standard_normal(shape)
    n_read = rng.standard_normal(shape)
    u_out = rng.random(shape)
    has_spec = specular is not None
    if has_spec:
        spec = np.ascontiguousarray(np.broadcast_to(np.asarray(specular, dtype=bool), shape))
        u_spec = rng.random(shape)
    else:
        spec = np.zeros((1, 1), dtype=bool)
        u_spec = np.zeros((1, 1))
    r = np.ascontiguousarray(r)
    cosv = np.ascontiguousarray(cosv)
    refl = np.ascontiguousarray(refl)
    d = np.empty(shape)
    amp = np.empty(shape)
    bad = np.empty(shape, dtype=np.bool_)
    bad_rows = np.empty(shape[0] + 1, dtype=np.int64)  # bad pixels before each row
    lo_slope = (TABLE_C1_SIGMA_MM[1] - TABLE_C1_SIGMA_MM[0]) / 0.7
    hi_slope = TABLE_C1_SIGMA_MM[3] - TABLE_C1_SIGMA_MM[2]
    nb = _measure_pass1(
        r, cosv, refl, u_mix, n_dist, n_shot, n_read, u_out, spec, u_spec, has_spec,
        cam.amplitude_gain, cam.mixed_threshold_m, cam.mixed_probability, cam.max_sigma_mm,
        cam.amplitude_read_noise, cam.outlier_fraction, cam.specular_probability,
        TABLE_C1_RANGE_M, TABLE_C1_SIGMA_MM, lo_slope, hi_slope, d, amp, bad, bad_rows,
    )  # fmt: skip
    L = cam.ambiguity_range_m
    if nb:
        d_bad = rng.random(nb) * L
        a_bad = rng.exponential(cam.outlier_amplitude, nb)
    else:
        d_bad = a_bad = np.zeros(0)
    dist_mm = np.empty(shape, np.uint16)
    amplitude = np.empty(shape, np.uint16)
    xyz = np.empty((3, *shape), np.int16)
    rays_c = np.ascontiguousarray(rays, dtype=np.float64)
    _measure_pass2(
        d, amp, bad, bad_rows, d_bad, a_bad, L, float(cam.saturation), rays_c, dist_mm,
        amplitude, xyz,
    )  # fmt: skip
    return ToFFrame(amplitude, dist_mm, xyz[0], xyz[1], xyz[2])


if HAVE_NUMBA:

    @njit(cache=True)
    def _interp_c1(x, xp, fp):  # pragma: no cover - compiled
        # np.interp's arithmetic (numpy/_core/src/multiarray/compiled_base.c) for a sorted xp
        n = xp.shape[0]
        if x < xp[0]:
            return fp[0]
        if x > xp[n - 1]:
            return fp[n - 1]
        if x == xp[n - 1]:
            return fp[n - 1]
        j = 0
        while j + 1 < n and xp[j + 1] <= x:
            j += 1
        if xp[j] == x:
            return fp[j]
        slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
        return slope * (x - xp[j]) + fp[j]

    @njit(parallel=True, cache=True)
    def _measure_pass1(
        r, cosv, refl, u_mix, n_dist, n_shot, n_read, u_out, spec, u_spec, has_spec,
        gain, thr, p_mix, max_sigma, read_noise, p_out, p_spec, xp, fp, lo_slope, hi_slope,
        d_out, amp_out, bad_out, bad_rows,
    ):  # fmt: skip  # pragma: no cover - compiled
        h, w = r.shape
        inf = np.inf
        for pi in numba.prange(h):
            i = np.int64(pi)  # the prange index may be unsigned: keep max(i - 1, 0) integer
            row_bad = 0
            for j in range(w):
                rv = r[i, j]
                hit = np.isfinite(rv) and rv > 0
                rr = rv if hit else inf
                amp = gain * refl[i, j] * abs(cosv[i, j]) / rr**2 if hit else 0.0
                big = rr if np.isfinite(rr) else 1e3
                # the 4 neighbours (edge-padded), up, down, left, right; first largest wins
                best_d = -1.0
                other = 0.0
                aother = 0.0
                for q in range(4):
                    ii, jj = i, j
                    if q == 0:
                        ii = max(i - 1, 0)
                    elif q == 1:
                        ii = min(i + 1, h - 1)
                    elif q == 2:
                        jj = max(j - 1, 0)
                    else:
                        jj = min(j + 1, w - 1)
                    rn = r[ii, jj]
                    hn = np.isfinite(rn) and rn > 0
                    nb_r = rn if hn else 1e3
                    dq = abs(nb_r - big)
                    if dq > best_d:
                        best_d = dq
                        other = nb_r
                        aother = gain * refl[ii, jj] * abs(cosv[ii, jj]) / rn**2 if hn else 0.0
                mix = (best_d > thr) and (u_mix[0, i, j] < p_mix) and np.isfinite(rr)
                mix = mix and other < 1e3
                if mix:
                    wgt = u_mix[1, i, j]
                    rr = wgt * big + (1 - wgt) * other
                    amp = wgt * amp + (1 - wgt) * aother
                if hit:
                    ref_amp = gain / rr**2
                    dv = rr
                else:
                    ref_amp = 1.0
                    dv = 0.0
                s = _interp_c1(dv, xp, fp)
                if dv > 3.0:
                    s = fp[3] + hi_slope * (dv - 3.0)
                if dv < 0.3:
                    s = max(fp[0] + lo_slope * (dv - 0.3), 0.5)
                sigma = s * np.sqrt(ref_amp / max(amp, 1e-9))
                sigma = min(sigma, max_sigma) / 1000.0
                dv = dv + sigma * n_dist[i, j]
                amp = amp + np.sqrt(max(amp, 0.0)) * n_shot[i, j]
                amp = amp + read_noise * n_read[i, j]
                b = (not hit) or (u_out[i, j] < p_out)
                if has_spec:
                    b = b or (spec[i, j] and u_spec[i, j] < p_spec)
                d_out[i, j] = dv
                amp_out[i, j] = amp
                bad_out[i, j] = b
                row_bad += 1 if b else 0
            bad_rows[i + 1] = row_bad
        # bad_rows[i]: the bad pixels of the rows before row i (their draws' offset, pass 2)
        bad_rows[0] = 0
        for i in range(h):
            bad_rows[i + 1] += bad_rows[i]
        return bad_rows[h]

    @njit(cache=True)
    def _clip_rint(x, lo, hi):  # pragma: no cover - compiled
        v = np.rint(x)
        return lo if v < lo else hi if v > hi else v

    @njit(parallel=True, cache=True)
    def _measure_pass2(
        d, amp, bad, bad_rows, d_bad, a_bad, L, saturation, rays, dist_mm, amplitude, xyz
    ):  # pragma: no cover - compiled
        h, w = d.shape
        for i in numba.prange(h):
            k = bad_rows[i]  # the row's outliers take the draws after the earlier rows'
            for j in range(w):
                dv = d[i, j]
                av = amp[i, j]
                if bad[i, j]:
                    dv = d_bad[k]
                    av = a_bad[k]
                    k += 1
                # np.mod for floats (npy_divmod): fmod, moved into [0, L) for L > 0
                m = np.fmod(dv, L)
                if m != 0.0:
                    if m < 0.0:
                        m += L
                else:
                    m = 0.0
                dm = _clip_rint(m * 1000.0, 0.0, 65_535.0)
                dist_mm[i, j] = np.uint16(dm)
                amplitude[i, j] = np.uint16(_clip_rint(av, 0.0, saturation))
                for c in range(3):
                    xyz[c, i, j] = np.int16(_clip_rint(dm * rays[i, j, c], -32_768.0, 32_767.0))
